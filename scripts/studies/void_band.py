"""How far one void's damage spreads in a dense sample under the shipped pulse.

One 50 µm void, 0.25 mm behind the face of a dense 0.6 mm polycrystal strip (the
shipped material, fracture energies and friction: configs/pzt_9p3.toml's choices), under
the 150 m/s, 138.5 ns square pulse, with a 0.1 mm trap ending in the dashpot. At
``--time`` the script counts the sample particles with damage > 0.5 and divides by the
void's particle count (π (25 µm)² x 1.155 per µm²), and gives the mean damage farther
than 0.1 mm from the void's centre. Each variant changes one knob (``--set`` strings;
``width=`` sets the periodic width). The question it answers: does the void's damage
stay local, as the source's isolated-void figures show (four shear cracks, fragments
filling the void), or cross the whole periodic width, as the 0.5 % runs' damage maps show
(README "Reproduction")?

    python scripts/studies/void_band.py                      # every variant, ~6 min here
    python scripts/studies/void_band.py --only default width_0.4mm --time 2.2e-7
    python scripts/studies/void_band.py --set model.law=rotational --only default \
        width_0.1mm width_0.4mm                              # the same under another law

``--set`` goes on top of every variant (docs/rotational-law.md, "Both laws side by side").
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from lsmshock.config import load_config
from lsmshock.sample import build_sample
from lsmshock.sample.lattice import REGION_SAMPLE
from lsmshock.solver import Simulation

VOID_X_M, VOID_D_M = 2.5e-4, 5e-5
VARIANTS = {
    "default": [],
    "width_0.1mm": ["width=1e-4"],
    "width_0.4mm": ["width=4e-4"],
    "single_crystal": ["grains.enabled=false"],
    "grain_8J": ["fracture.grain_energy_j_m2=8"],
    "friction_0": ["contact.friction=0"],
    "friction_0.6": ["contact.friction=0.6"],
    "cap_T0.2": ["contact.friction_cap_time=0.2", "run.dt_safety=0.2"],
    "friction_spring": ["contact.friction_law=spring"],
    "width_0.1mm_spring": ["width=1e-4", "contact.friction_law=spring"],
    "width_0.4mm_spring": ["width=4e-4", "contact.friction_law=spring"],
    "v_100": ["loading.velocity_m_s=100"],
}


def scene(knobs: list[str], extra: list[str] = ()) -> Simulation:
    width = 2e-4
    sets = []
    for k in knobs:
        if k.startswith("width="):
            width = float(k.split("=", 1)[1])
        else:
            sets.append(k)
    void = f"{{x_m={VOID_X_M}, y_m={width / 2}, diameter_m={VOID_D_M}}}"
    cfg = load_config(
        "configs/pzt_9p3.toml",
        [
            "lattice.length_m=6e-4",
            f"lattice.width_m={width}",
            "voids.porosity=0",
            f"voids.explicit=[{void}]",
            *sets,
            *extra,
        ],
    )
    return Simulation(build_sample(cfg)[0], cfg)


def measure(sim: Simulation, t_s: float) -> dict:
    t0 = time.perf_counter()
    sim.advance(round(t_s / sim.dt_s))
    damage = sim.damage()
    keep = sim.sample.region == REGION_SAMPLE
    x0, y0 = sim.sample.position_m[:, 0], sim.sample.position_m[:, 1]
    r = np.hypot(x0 - x0[keep].min() - VOID_X_M, y0 - sim.sample.width_m / 2)
    void_particles = math.pi * (VOID_D_M / 2) ** 2 / sim.net.area_m2
    return {
        "heavy_over_void": float(np.count_nonzero(keep & (damage > 0.5)) / void_particles),
        "mean_damage_far": float(damage[keep & (r > 1e-4)].mean()),
        "mean_damage": float(damage[keep].mean()),
        "wall_s": time.perf_counter() - t0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", nargs="*", choices=list(VARIANTS), help="variants to run")
    ap.add_argument("--time", type=float, default=2.2e-7, help="time of the count (s)")
    ap.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    print(f"damage at {args.time * 1e9:.0f} ns; heavy = damage > 0.5, over the void's area")
    if args.extra:
        print("on top of every variant: " + " ".join(args.extra))
    print(f"{'variant':16s} {'heavy/void':>10s} {'far mean':>9s} {'mean':>7s} {'wall s':>7s}")
    for name in args.only or list(VARIANTS):
        m = measure(scene(VARIANTS[name], args.extra), args.time)
        print(
            f"{name:16s} {m['heavy_over_void']:10.1f} {m['mean_damage_far']:9.3f} "
            f"{m['mean_damage']:7.3f} {m['wall_s']:7.1f}",
            flush=True,
        )


if __name__ == "__main__":
    main()

"""Energy drift of long elastic runs (issue 6: numerical stability at the extremes).

Two scenes, each stepped ``--steps`` steps (default 1e5) at ``run.dt_safety`` = 0.2 (the
default) and 0.9 (close to the bound min_i √(2 m / Σ_j ‖k_ij‖), docs/model.md §7):

* ``clamped``: a dense elastic lattice held by a piston at rest (a fixed wall), free at
  the right, every particle given a random velocity (σ = 1 m/s): every mode excited, no
  contact, a linear Hamiltonian system. Printed: the shadow energy
  H̃ = KE + ½ uᵀKu − (Δt²/8m) Σ|f|², which velocity Verlet conserves exactly on a linear
  network (its largest deviation and its drift, the mean of the last tenth of the run
  minus that of the first tenth, both over H̃0), and the band of the measured energy
  E/E0 − 1 against its bound c/(1 − c), c = (ω_max Δt/2)².
* ``flyer``: an elastic flyer (bonds unbreakable) striking a strip of the same material:
  contact and friction at the interface, then two free bodies ringing. Printed:
  unaccounted_energy_j over the flyer's kinetic energy at the end of the impact and at
  the end of the run, and its drift in between.

    python scripts/studies/stability_long.py [--steps 100000] [--threads 1] [--size 10e-6]

A few hundred particles step 10-20x faster on one thread than on two (``--threads``).
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np

from lsmshock import statics
from lsmshock.config import load_config
from lsmshock.loading import wave_speeds
from lsmshock.observables import bond_forces_at
from lsmshock.sample import build_sample
from lsmshock.scenes import UNBREAKABLE
from lsmshock.solver import Simulation

CHUNK = 1000


def scene(sets: list[str]) -> Simulation:
    cfg = load_config(None, sets)
    return Simulation(build_sample(cfg)[0], cfg)


def max_frequency(sim: Simulation) -> float:
    """ω_max (rad/s) of the free (not driven) particles (lsmshock.statics.max_frequency)."""
    return statics.max_frequency(sim.net, np.repeat(sim.drive.not_driven, 2), sim.state.intact)


def shadow_energy(sim: Simulation) -> float:
    f = bond_forces_at(sim.net, sim.state.u, sim.state.intact)[sim.drive.not_driven]
    m, dt = sim.net.mass_kg, sim.dt_s
    return sim.kinetic_energy() + sim.elastic_energy() - dt * dt / (8 * m) * float(np.sum(f * f))


def tenth_drift(x: np.ndarray) -> float:
    k = max(1, len(x) // 10)
    return float(x[-k:].mean() - x[:k].mean())


def clamped(size_m: float, safety: float, steps: int) -> dict:
    sim = scene(
        [
            f"lattice.length_m={size_m}",
            f"lattice.width_m={0.69 * size_m}",
            "grains.enabled=false",
            "loading.velocity_m_s=0",
            *UNBREAKABLE,
            f"run.dt_safety={safety}",
        ]
    )
    omega = max_frequency(sim) if sim.net.n <= 1500 else math.nan
    free = sim.drive.not_driven
    sim.state.v[free] = np.random.default_rng(1).normal(0.0, 1.0, (int(free.sum()), 2))
    e0, h0 = sim.kinetic_energy(), shadow_energy(sim)
    t0 = time.perf_counter()
    e, h = [], []
    while sim.step < steps:
        sim.advance(min(CHUNK, steps - sim.step))
        e.append((sim.kinetic_energy() + sim.elastic_energy()) / e0 - 1)
        h.append(shadow_energy(sim) / h0 - 1)
    e, h = np.array(e), np.array(h)
    c = (omega * sim.dt_s / 2) ** 2
    return {
        "particles": sim.net.n,
        "dt_ps": sim.dt_s * 1e12,
        "steps": sim.step,
        "H_max_dev": float(np.abs(h).max()),
        "H_drift": tenth_drift(h),
        "E_min": float(e.min()),
        "E_max": float(e.max()),
        "E_bound": c / (1 - c),
        "E_drift": tenth_drift(e),
        "contact": len(sim.state.pairs.cand),
        "wall_s": time.perf_counter() - t0,
    }


def flyer(size_m: float, safety: float, steps: int) -> dict:
    sim = scene(
        [
            f"lattice.length_m={4 * size_m}",
            f"lattice.width_m={0.69 * size_m}",
            "grains.enabled=false",
            "loading.kind=flyer",
            f"loading.flyer_thickness_m={1.5 * size_m}",
            "loading.velocity_m_s=100",
            *UNBREAKABLE,
            f"run.dt_safety={safety}",
        ]
    )
    c_l, _ = wave_speeds(sim.cfg)
    impact = math.ceil(2 * 1.5 * size_m / c_l / sim.dt_s) + 200  # pulse 2 d_f / c_L, margin
    t0 = time.perf_counter()
    r = []
    while sim.step < steps:
        sim.advance(min(CHUNK, steps - sim.step))
        d = sim.diagnostics()
        r.append((sim.step, d["unaccounted_energy_j"] / d["initial_kinetic_energy_j"]))
    after = [x for s, x in r if s >= impact]
    d = sim.diagnostics()
    return {
        "particles": sim.net.n,
        "dt_ps": sim.dt_s * 1e12,
        "steps": sim.step,
        "after_impact": after[0],
        "final": r[-1][1],
        "drift": r[-1][1] - after[0],
        "dissipated": d["dissipated_energy_j"] / d["initial_kinetic_energy_j"],
        "finite": bool(np.isfinite(sim.state.u).all() and np.isfinite(sim.state.v).all()),
        "wall_s": time.perf_counter() - t0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=float, default=1e5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--size", type=float, default=10e-6, help="clamped lattice length (m)")
    a = ap.parse_args()
    numba.set_num_threads(a.threads)
    steps = int(a.steps)
    print(f"clamped elastic lattice, random velocities, {steps:,} steps")
    print(
        f"{'dt_safety':>9} {'n':>5} {'dt ps':>6} {'max|dH|/H0':>11} {'H drift':>10} "
        f"{'E/E0-1 min':>11} {'max':>9} {'bound':>9} {'E drift':>10} {'wall s':>7}"
    )
    for safety in (0.2, 0.9):
        r = clamped(a.size, safety, steps)
        print(
            f"{safety:>9} {r['particles']:>5} {r['dt_ps']:>6.2f} {r['H_max_dev']:>11.2e} "
            f"{r['H_drift']:>10.2e} {r['E_min']:>11.3e} {r['E_max']:>9.3e} "
            f"{r['E_bound']:>9.3e} {r['E_drift']:>10.2e} {r['wall_s']:>7.1f}"
        )
    print(f"\nelastic flyer at 100 m/s on a strip (contact, friction 0.3), {steps:,} steps")
    print(
        f"{'dt_safety':>9} {'n':>5} {'dt ps':>6} {'unacc/KE0 after impact':>23} "
        f"{'final':>10} {'drift':>10} {'dissipated':>10} {'finite':>6} {'wall s':>7}"
    )
    for safety in (0.2, 0.9):
        r = flyer(a.size, safety, steps)
        print(
            f"{safety:>9} {r['particles']:>5} {r['dt_ps']:>6.2f} {r['after_impact']:>23.3e} "
            f"{r['final']:>10.3e} {r['drift']:>10.2e} {r['dissipated']:>10.3e} "
            f"{str(r['finite']):>6} {r['wall_s']:>7.1f}"
        )


if __name__ == "__main__":
    main()

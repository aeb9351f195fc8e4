"""Sweeps of the solver at its extremes (issue 6: numerical stability), as tables.

* ``velocity``: piston and flyer, elastic (bonds unbreakable) and fracturing (default
  fracture energies), v = 1 ... 3000 m/s, on a dense strip (``--length`` x ``--width``;
  ``--porous`` adds 9.3 % voids of 4 µm, tolerance 0.01, and 5 µm grains). Each run
  lasts until the elastic front has crossed 90 % of the sample. Columns: the least
  distance between any two particles over the run (sampled every step, periodic in y)
  in units of l; the compression it stands for over the plateau strain
  ε = u_p / c_L (docs/model.md §6); the unaccounted energy over the energy put in at the end
  and its largest magnitude after the first tenth of the run; the dissipated share;
  broken bonds; x momentum minus what the piston gave (or the flyer had), relative;
  whether any state was non-finite.
* ``dt``: an elastic and a fracturing piston run at 10 m/s with dt at fractions of the
  bound min_i √(2 m / Σ_j ‖k_ij‖) and of the true Δt_crit = 2 / ω_max (ω_max from the
  dynamical matrix; dt forced past the bound on the Simulation): how the run ends
  (healthy, or the step at which Simulation.healthy() reports the blow-up), energy error,
  broken bonds.
* ``geometry``: the degenerate geometries (``lsmshock.scenes.GEOMETRIES``, which
  tests/physics/test_extremes.py runs too) at 300 m/s.

    python scripts/studies/stability_extremes.py [velocity|dt|geometry ...] [--length 100e-6]
        [--width 20e-6] [--porous] [--threads 1]
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np
from scipy.spatial import cKDTree

from lsmshock import statics
from lsmshock.config import load_config
from lsmshock.loading import wave_speeds
from lsmshock.sample import build_sample
from lsmshock.scenes import GEOMETRIES, UNBREAKABLE
from lsmshock.solver import Simulation

VELOCITIES = (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0)


def scene(sets: list[str], dt_s: float | None = None) -> Simulation:
    cfg = load_config(None, sets)
    return Simulation(build_sample(cfg)[0], cfg, dt_s=dt_s)


def min_pair_distance(sim: Simulation) -> float:
    xy = sim.positions()
    w = sim.net.width_m
    y = np.mod(xy[:, 1], w)
    y[y >= w] = 0.0
    x = xy[:, 0] - xy[:, 0].min()
    pts = np.column_stack([x, y])
    d, _ = cKDTree(pts, boxsize=[2.0 * x.max() + w, w]).query(pts, k=2)
    return float(d[:, 1].min()) / sim.net.spacing_m


def put_in(d: dict) -> float:
    return d["work_done_j"] + d["initial_kinetic_energy_j"]


def momentum_error(sim: Simulation, p0: float) -> float:
    expected = (
        p0 if sim.cfg.loading.kind == "flyer" else float(sim.state.accumulator("impulse_x_n_s"))
    )
    return sim.momentum_x() / expected - 1 if expected else math.nan


def shock_run(sets: list[str], steps: int) -> dict:
    """Step by step: least pair distance, energy error, finiteness, momentum balance."""
    sim = scene(sets)
    p0 = sim.momentum_x()
    least, worst, finite = min_pair_distance(sim), 0.0, True
    t0 = time.perf_counter()
    while sim.step < steps:
        sim.advance(1)
        if not (np.isfinite(sim.state.u).all() and np.isfinite(sim.state.v).all()):
            finite = False
            break
        least = min(least, min_pair_distance(sim))
        if sim.step >= steps // 10:
            d = sim.diagnostics()
            worst = max(worst, abs(d["unaccounted_energy_j"]) / put_in(d))
    d = sim.diagnostics()
    return {
        "sim": sim,
        "least": least,
        "error": d["unaccounted_energy_j"] / put_in(d),
        "worst": worst,
        "dissipated": d["dissipated_energy_j"] / put_in(d),
        "broken": d["broken_bonds"],
        "momentum": momentum_error(sim, p0),
        "finite": finite,
        "wall_s": time.perf_counter() - t0,
    }


def velocity_table(length: float, width: float, porous: bool) -> None:
    base = [f"lattice.length_m={length}", f"lattice.width_m={width}"]
    base += (
        [
            "grains.size_m=5e-6",
            "voids.porosity=0.093",
            "voids.diameter_m=4e-6",
            "voids.tolerance=0.01",
        ]
        if porous
        else ["grains.enabled=false"]
    )
    flyer = ["loading.kind=flyer", f"loading.flyer_thickness_m={length / 3}"]
    print(
        f"{'kind':>6} {'bonds':>11} {'v m/s':>6} {'steps':>5} {'d_min/l':>8} "
        f"{'(1-d)/eps':>9} {'unacc/in':>10} {'worst':>9} {'dissip':>8} {'broken':>6} "
        f"{'dp/p':>9} {'finite':>6} {'wall s':>6}"
    )
    for kind in ("piston", "flyer"):
        for bonds in ("elastic", "fracturing"):
            for v in VELOCITIES:
                sets = [*base, f"loading.velocity_m_s={v}"]
                sets += flyer if kind == "flyer" else []
                sets += UNBREAKABLE if bonds == "elastic" else []
                cfg = load_config(None, sets)
                c_l, _ = wave_speeds(cfg)
                dt = cfg.run.dt_safety * scene(sets).dt_bound_s
                r = shock_run(sets, math.ceil(0.9 * length / c_l / dt))
                eps = (v if kind == "piston" else v / 2) / c_l
                print(
                    f"{kind:>6} {bonds:>11} {v:>6g} {r['sim'].step:>5} {r['least']:>8.4f} "
                    f"{(1 - r['least']) / eps:>9.3f} {r['error']:>10.2e} {r['worst']:>9.2e} "
                    f"{r['dissipated']:>8.2e} {r['broken']:>6} {r['momentum']:>9.1e} "
                    f"{str(r['finite']):>6} {r['wall_s']:>6.1f}",
                    flush=True,
                )


def max_frequency(sim: Simulation) -> float:
    """ω_max (rad/s) of the free (not driven) particles (lsmshock.statics.max_frequency)."""
    return statics.max_frequency(sim.net, np.repeat(sim.drive.not_driven, 2), sim.state.intact)


def dt_table(steps: int = 3000) -> None:
    base = [
        "lattice.length_m=12e-6",
        "lattice.width_m=10.4e-6",
        "grains.enabled=false",
        "loading.velocity_m_s=10",
    ]
    probe = scene(base)
    bound, crit = probe.dt_bound_s, 2.0 / max_frequency(probe)
    print(f"bound {bound * 1e12:.2f} ps, true critical 2/omega_max {crit * 1e12:.2f} ps")
    print(
        f"{'bonds':>11} {'dt / bound':>10} {'dt / crit':>9} {'ends':>24} {'unacc/in':>10} "
        f"{'broken':>6}"
    )
    cases = [(f, f * bound) for f in (0.2, 0.5, 0.9, 1.0)]
    cases += [(f * crit / bound, f * crit) for f in (0.9, 0.98, 1.0, 1.01, 1.02, 1.1, 1.3, 2.0)]
    for bonds in ("elastic", "fracturing"):
        for _, dt in cases:
            sim = scene([*base, *(UNBREAKABLE if bonds == "elastic" else [])], dt_s=dt)
            ends = "healthy"
            while sim.step < steps:
                sim.advance(min(200, steps - sim.step))
                ok, _ = sim.healthy()
                if not ok:
                    ends = f"blow-up at step {sim.step}"
                    break
            d = sim.diagnostics()
            err = d["unaccounted_energy_j"] / put_in(d) if put_in(d) > 0 else math.nan
            print(
                f"{bonds:>11} {dt / bound:>10.3f} {dt / crit:>9.3f} {ends:>24} "
                f"{err:>10.2e} {d['broken_bonds']:>6}",
                flush=True,
            )


def geometry_table(steps: int = 300) -> None:
    print(
        f"{'geometry':>15} {'n':>5} {'bonds':>11} {'d_min/l':>8} {'unacc/in':>10} "
        f"{'broken':>6} {'dp/p':>9} {'finite':>6}"
    )
    for name, sets in GEOMETRIES.items():
        for bonds in ("elastic", "fracturing"):
            full = [*sets, "loading.velocity_m_s=300", *(UNBREAKABLE if bonds == "elastic" else [])]
            r = shock_run(full, steps)
            print(
                f"{name:>15} {r['sim'].net.n:>5} {bonds:>11} {r['least']:>8.4f} "
                f"{r['error']:>10.2e} {r['broken']:>6} {r['momentum']:>9.1e} "
                f"{str(r['finite']):>6}",
                flush=True,
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tables", nargs="*", default=["velocity", "dt", "geometry"])
    ap.add_argument("--length", type=float, default=100e-6)
    ap.add_argument("--width", type=float, default=20e-6)
    ap.add_argument("--porous", action="store_true")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    numba.set_num_threads(a.threads)
    for t in a.tables:
        print(f"\n== {t}")
        {
            "velocity": lambda: velocity_table(a.length, a.width, a.porous),
            "dt": dt_table,
            "geometry": geometry_table,
        }[t]()


if __name__ == "__main__":
    main()

"""Benchmark lsmshock's stepping in bond-updates/s, side by side with LAMMPS's BPM bonds.

* rate = ``sim.net.n_bonds`` (bonds at the start) x steps / wall time of ``sim.advance``
  alone, after an untimed warm-up ``advance`` (compiles); best of ``--repeat`` advances; 1 and
  2 Numba threads, a fresh Simulation each. Scenes of ~n particles (1.155 per um^2, width
  0.4 mm x sqrt(n / 1e6)): ``dense`` (one crystal, piston at 10 m/s, elastic), ``porous``
  (configs/pzt_9p3.toml: 9.3 % voids, 10 um grains, flyer 1/9 of the length, at 10 m/s:
  nearly elastic, the bond kernel) and ``porous_damaged`` (300 m/s, warmed up
  ``--damage-warmup`` steps: the contact cost). Voids 50 um from 5e5 particles, else 10 um
  (5 um below 3e4). Each rate carries the contact candidates, broken bonds, pair-list rebuilds and
  the 1-min load average (2-thread figures are worthless on a busy machine).
* LAMMPS (scripts/bench_lammps.py) ``bond_style bpm/spring`` for the seed law,
  ``bpm/rotational`` (shear springs, particle rotations) under ``--law rotational``, 1 and
  2 MPI ranks, on the dense lattice's
  n_cols x n_rows, same steps; ratio = lsmshock(t threads) / LAMMPS(t ranks), each
  lsmshock timing taken right before its LAMMPS one, ``--rounds`` times; the median
  ratio and the range are the figures (the machine drifts between minutes).
* Peak RSS (getrusage ru_maxrss, the process's high-water mark) after each size.
* Largest size: each kernel of a step timed alone (best of ``KERNEL_CALLS``) on copies of
  the simulation's arrays, called as ``ki.run_steps`` calls it (one fused kick-drift a
  step; ``build_pairs`` is a whole rebuild, ``Stepper.rebuild_pairs``, only at
  rebuilds), and the bandwidth bound of bond_forces: bytes of one pass (read u,
  neighbour, tri_mask, intact, threshold when per slot; write f, intact) per bond, over
  the streaming bandwidth of a = b + s c on 80 MB arrays, best of 5, by
  numpy (one thread, two passes: 5 arrays moved) and a Numba prange loop (1 and 2
  threads).

    python scripts/bench_solver.py [--sizes 1e5 1e6] [--steps 200] [--no-lammps] [--csv F]
    python scripts/bench_solver.py --quick      # 1e4 particles, 50 steps, no LAMMPS
    python scripts/bench_solver.py --sizes 1e6 --scenes dense --law rotational --no-lammps

``--law rotational`` times the rotational spring law (no kernel split; LAMMPS
bpm/rotational); ``--law seed rotational`` times both laws in one invocation, each with
its LAMMPS rounds (issue 16's comparison: the seed kernel, the rotational kernel and
bpm/rotational side by side); ``--scenes`` picks the scenes.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import sys
import time
from pathlib import Path

import numba
import numpy as np

from lsmshock.config import load_config
from lsmshock.kernels import bonds as kb
from lsmshock.kernels import contact as kc
from lsmshock.kernels import fast_contact as fc
from lsmshock.kernels import integrate as ki
from lsmshock.kernels import pairs as kp
from lsmshock.kernels import rotational as kr
from lsmshock.sample.build import build_sample
from lsmshock.scenes import PARTICLES_PER_UM2, dense_config
from lsmshock.solver import Simulation

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_lammps import lammps_rate  # noqa: E402

LAMMPS_STYLE = {"seed": "bpm/spring", "rotational": "bpm/rotational"}  # the same model's bonds

PZT = HERE.parent / "configs" / "pzt_9p3.toml"
THREADS = (1, 2)
SCENES = ("dense", "porous", "porous_damaged")
KERNEL_CALLS = 20
RECORDS: list[dict] = []


def log(msg: str) -> None:
    print(f"[bench_solver] {msg}", file=sys.stderr, flush=True)


def emit(rec: dict) -> None:
    RECORDS.append(rec)
    print(json.dumps(rec), flush=True)


def scene_config(scene: str, n: float, law: str = "seed"):
    """Config of ``scene`` with about ``n`` particles, impactor included, under the
    spring law ``law``."""
    if scene == "dense":
        return dense_config(n, f"model.law={law}")
    width_um = 400 * (n / 1e6) ** 0.5
    total_um = n / (PARTICLES_PER_UM2 * width_um)
    sets = [f"lattice.width_m={width_um * 1e-6:.6e}"]
    d_um = 50 if n >= 5e5 else 10 if n >= 3e4 else 5
    sets += [f"lattice.length_m={total_um * 8 / 9 * 1e-6:.6e}", f"voids.diameter_m={d_um}e-6"]
    sets += [f"loading.flyer_thickness_m={total_um / 9 * 1e-6:.6e}"]
    v = 300 if scene == "porous_damaged" else 10
    # the scene as it stood for the figures in the README: no trap, free end, dt 0.2 x
    sets += ["loading.trap_length_m=0", 'loading.right_boundary="free"', "run.dt_safety=0.2"]
    sets += ["loading.kind=flyer", "loading.pulse_duration_s=0"]  # the config's is a pulse
    return load_config(PZT, [*sets, f"loading.velocity_m_s={v}", f"model.law={law}"])


def measure(sample, cfg, threads: int, steps: int, warmup: int, repeat: int):
    """Fresh Simulation, warm-up advance, best-of-``repeat`` timed advance."""
    numba.set_num_threads(threads)
    sim = Simulation(sample, cfg)
    wall, rebuilds = measure_sim(sim, steps, warmup, repeat)
    return sim, wall, rebuilds


def measure_sim(sim, steps: int, warmup: int, repeat: int) -> tuple[float, float]:
    """Best-of-``repeat`` wall time of ``sim.advance(steps)`` after a warm-up advance, and
    the pair-list rebuilds per timed advance."""
    sim.advance(warmup)
    best, before = float("inf"), sim.stepper.rebuilds
    for _ in range(repeat):
        t0 = time.perf_counter()
        sim.advance(steps)
        best = min(best, time.perf_counter() - t0)
    return best, (sim.stepper.rebuilds - before) / repeat


def time_call(fn, *args) -> float:
    """Best of ``KERNEL_CALLS`` calls (s), after one call that compiles and touches."""
    fn(*args)
    best = float("inf")
    for _ in range(KERNEL_CALLS):
        t0 = time.perf_counter()
        fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best


def kernel_split(sim, scene: str, threads: int, step_s: float) -> dict:
    """Seconds per call of each kernel of one step, on a copy of ``sim``'s state, with
    the records ``ki.run_steps`` passes them."""
    numba.set_num_threads(threads)
    st, stepper, b = sim.state.copy(), sim.stepper, sim.net.record
    p, law, pairs = st.particles, stepper.law, st.pairs
    springs = sim.net.spring_law
    if springs.rotational:  # its bond kernel and the spin's kick-drift (kernels/rotational.py)
        t = {"rotational_forces": time_call(kr.rotational_forces, p, b, springs, sim.dt_s)}
        h_spin = 0.5 * sim.dt_s / springs.inertia
        drive, ctl = stepper.drive.record(), stepper.control
        t["spin_kick_drift"] = time_call(kr.spin_kick_drift, p, drive, 2 * h_spin, ctl, b.spacing)
    else:
        t = {"bond_forces": time_call(kb.bond_forces, p, b)}
    t["count_broken_slots"] = time_call(kb.count_broken_slots, b.intact0, st.intact)
    if len(pairs.cand):
        # a whole rebuild as the solver does it (candidates, skins, the fast split, the
        # pair list and the fast grid), from the current state: the candidates may have
        # grown since the last rebuild of the advance, so their count is taken after it
        t["build_pairs"] = time_call(stepper.pair_policy.build, sim.net, p, st.acc.copy())
        t["contact_forces"] = time_call(kc.contact_forces, p, b, law, pairs, False)
        if len(pairs.fast):  # the fast fragments, searched each step (kernels/fast_contact.py)
            t["fast_contacts"] = time_call(fc.fast_contacts, p, b, law, pairs, False)
        t["max_drift_ratio2"] = time_call(kp.max_drift_ratio2, p, b, pairs)
    h = 0.5 * sim.dt_s / b.mass
    t["kick_drift"] = time_call(ki.kick_drift, p, stepper.drive.record(), 2 * h, stepper.control)
    slots = st.slots
    t["slot_contacts"] = time_call(
        kc.slot_contacts, p, b, law, slots, np.zeros((1, 3)), False, sim.dt_s, True
    )
    # one fused kick-drift and one bond pass per step; the popcount runs every
    # contact.rebuild_after_steps steps
    per_step = sum(t.values()) - t.get("build_pairs", 0.0) - t["count_broken_slots"]
    rec = {"kind": "kernels", "scene": scene, "threads": threads, "step_s": step_s}
    rec |= {f"{k}_s": s for k, s in t.items()} | {"sum_per_step_s": per_step}
    rec |= {f"{k}_frac": s / step_s for k, s in t.items() if k != "build_pairs"}
    return rec


@numba.njit(parallel=True)
def _triad(a, b, c, s):
    for i in numba.prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


def bandwidth() -> dict:
    """Streaming bandwidth (GB/s) of a = b + s c, 80 MB per array, best of 5."""
    size = 10_000_000
    a, b, c = np.zeros(size), np.full(size, 1.0), np.full(size, 2.0)

    def best(fn) -> float:
        fn()
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return min(times)

    def np_triad():
        np.multiply(c, 3.0, out=a)
        np.add(a, b, out=a)

    out = {"kind": "bandwidth", "numpy_gb_s": 5 * a.nbytes / best(np_triad) / 1e9}
    for t in THREADS:
        numba.set_num_threads(t)
        out[f"numba_triad_{t}t_gb_s"] = 3 * a.nbytes / best(lambda: _triad(a, b, c, 3.0)) / 1e9
    return out


def bond_bound(sim, scene: str, bw: dict, splits: list[dict]) -> dict:
    """Bytes per bond-update of bond_forces and the rate at the bandwidth bound."""
    n = sim.net
    read = sim.state.u.nbytes + n.neighbour.nbytes + n.tri_mask.nbytes + sim.state.intact.nbytes
    read += 0 if n.uniform_threshold else n.threshold_j.nbytes
    written = sim.state.f.nbytes + sim.state.intact.nbytes  # f, intact
    per_bond = (read + written) / n.n_bonds
    rec = {"kind": "bond_bound", "scene": scene, "bytes_per_bond_update": per_bond}
    rec["bound_numpy_per_s"] = bw["numpy_gb_s"] * 1e9 / per_bond
    for s in splits:
        t = s["threads"]
        bound = bw[f"numba_triad_{t}t_gb_s"] * 1e9 / per_bond
        measured = n.n_bonds / s["bond_forces_s"]
        rec |= {f"bound_triad_{t}t_per_s": bound, f"bond_forces_{t}t_per_s": measured}
        rec[f"bond_forces_{t}t_of_bound"] = measured / bound
    return rec


def lammps_rounds(sample, cfg, n: float, args) -> None:
    """lsmshock and LAMMPS (bpm/spring, or bpm/rotational for the rotational law) on the
    dense lattice, one right after the other,
    ``--rounds`` times for each thread (rank) count; each round's ratio and their median.

    The machine's speed drifts from minute to minute (up to 2x between windows), so a
    ratio of two timings taken minutes apart mixes two machines; the spread of the
    rounds shows how far one ratio can be trusted.
    """
    style = LAMMPS_STYLE[args.law]
    for r in THREADS:
        ratios = []
        for k in range(args.rounds):
            sim, wall, _ = measure(sample, cfg, r, args.steps, args.warmup, args.repeat)
            ours = sim.net.n_bonds * args.steps / wall
            del sim
            log(f"  round {k + 1}, {r} thread(s)/rank(s): lsmshock {ours:.3e} /s; LAMMPS ...")
            lam = lammps_rate(
                sample.n_cols, sample.n_rows, args.steps, args.warmup, r, bond_style=style
            )
            emit({"kind": "lammps", "n_target": n, "round": k, "style": style, **lam})
            ratios.append(ours / lam["bond_updates_per_s"])
            rec = {"kind": "ratio", "n_target": n, "threads_or_ranks": r, "round": k}
            rec |= {"law": args.law, "lammps_style": style}
            emit(rec | {"lsmshock_per_s": ours, "ratio": ratios[-1]})
            log(f"    {lam['bond_updates_per_s']:.3e} /s; lsmshock / LAMMPS = {ratios[-1]:.2f}")
        rec = {"kind": "ratio_median", "n_target": n, "threads_or_ranks": r}
        rec |= {"law": args.law, "lammps_style": style}
        emit(rec | {"ratio": float(np.median(ratios)), "min": min(ratios), "max": max(ratios)})


def run_size(n: float, args, last: bool) -> None:
    for scene in args.scenes:
        cfg = scene_config(scene, n, args.law)
        log(f"n ~ {n:.0e}, {scene}: building the sample ...")
        sample, _ = build_sample(cfg)
        warm = args.damage_warmup if scene == "porous_damaged" else args.warmup
        splits = []
        for t in THREADS:
            sim, wall, rebuilds = measure(sample, cfg, t, args.steps, warm, args.repeat)
            rate = sim.net.n_bonds * args.steps / wall
            rec = {"kind": "lsmshock", "law": args.law, "scene": scene, "n_target": n}
            rec["threads"] = t
            rec |= {"n_particles": sim.net.n, "n_bonds": sim.net.n_bonds, "steps": args.steps}
            rec |= {"warmup": warm, "wall_s": wall, "bond_updates_per_s": rate}
            rec |= {
                "contact_candidates": len(sim.state.pairs.cand),
                "broken_bonds": sim.broken_counts()[0],
            }
            rec |= {"pair_rebuilds": rebuilds, "healthy": sim.healthy()[0], "dt_s": sim.dt_s}
            rec["loadavg_1min"] = os.getloadavg()[0]  # this process adds ~1
            log(
                f"  {t} thread(s): {rate:.3e} bond-updates/s, "
                f"{len(sim.state.pairs.cand)} candidates"
            )
            emit(rec)
            if last and scene != "porous":  # each kernel alone
                splits.append(kernel_split(sim, scene, t, wall / args.steps))
                emit(splits[-1])
        if splits and args.law == "seed":  # the bound is the seed kernel's traffic
            emit(bond_bound(sim, scene, args.bw, splits))
        if scene == "dense" and not args.no_lammps:
            lammps_rounds(sample, cfg, n, args)
        del sample
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2  # KiB -> GiB
    emit({"kind": "memory", "n_target": n, "peak_rss_gib": peak})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[1e5, 1e6], help="particles")
    ap.add_argument("--steps", type=int, default=200, help="timed steps per advance")
    ap.add_argument("--warmup", type=int, default=50, help="untimed steps before (and LAMMPS)")
    ap.add_argument("--damage-warmup", type=int, default=300, help="same, porous_damaged")
    ap.add_argument("--repeat", type=int, default=3, help="timed advances, best taken")
    ap.add_argument("--rounds", type=int, default=3, help="lsmshock / LAMMPS pairs per count")
    ap.add_argument("--no-lammps", action="store_true", help="skip the LAMMPS comparison")
    ap.add_argument("--quick", action="store_true", help="smoke test: 1e4, 50 steps, no LAMMPS")
    ap.add_argument("--csv", type=Path, help="also write every record to this CSV file")
    ap.add_argument(
        "--law",
        nargs="+",
        dest="laws",
        choices=["seed", "rotational"],
        default=["seed"],
        help="model.law; several are timed one after the other in this invocation",
    )
    ap.add_argument(
        "--scenes", nargs="+", default=list(SCENES), choices=SCENES, help="scenes to time"
    )
    args = ap.parse_args(argv)
    if args.quick:
        args.sizes, args.steps, args.warmup, args.damage_warmup = [1e4], 50, 10, 100
        args.no_lammps = True
    log(f"numba {numba.__version__}, up to {numba.config.NUMBA_NUM_THREADS} threads")
    args.bw = bandwidth()
    emit(args.bw)
    sizes = sorted(args.sizes)
    for law in dict.fromkeys(args.laws):  # each law's sizes in turn, one process
        args.law = law
        log(f"model.law = {law}")
        for n in sizes:
            run_size(n, args, last=n == sizes[-1])
    if args.csv:
        names = list(dict.fromkeys(k for r in RECORDS for k in r))
        with open(args.csv, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=names)
            w.writeheader()
            w.writerows(RECORDS)
    return 0


if __name__ == "__main__":
    sys.exit(main())

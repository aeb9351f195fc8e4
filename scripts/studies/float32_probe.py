"""Would a float32 state make the step faster? The per-step kernels that stream the state
(the bond kernel of each law, the fused kick-drift, the slot contacts), timed on float64
arrays and on float32 copies of u, v, f (θ, ω, moments and every accumulator left in
float64), alternating, in one invocation, before anyone builds `run.precision`.

    python scripts/studies/float32_probe.py [--n 1e6] [--threads 2] [--rounds 5]
        [--broken 0.3] [--json F]

Numba compiles each kernel again for float32 arrays (its arithmetic then mixes float32
loads with the float64 tables: float32 storage, float64 arithmetic). The scene is the
benchmark's dense lattice (lsmshock.scenes.dense_config) with a random ``--broken``
fraction of the bonds broken at rest and a small random strain, so that the slot
contacts have work; the state is the same for both precisions (float32 rounded from the
float64 one). Prints per kernel the best-of-calls time for each precision, the ratio
float32 / float64 per round, their median, and the largest force difference relative to
the largest force (what float32 storage costs in one evaluation).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numba
import numpy as np

from lsmshock.kernels import bonds as kb
from lsmshock.kernels import contact as kc
from lsmshock.kernels import integrate as ki
from lsmshock.kernels import rotational as kr
from lsmshock.sample.build import build_sample
from lsmshock.scenes import break_bonds, dense_config
from lsmshock.solver import Simulation

CALLS = 10


def best_of(call, calls: int = CALLS) -> float:
    best = np.inf
    for _ in range(calls):
        t = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t)
    return best


def scene(n: float, law: str, broken: float):
    cfg = dense_config(n, f"model.law={law}")
    sim = Simulation(build_sample(cfg)[0], cfg)
    rng = np.random.default_rng(1)
    l = sim.net.spacing_m
    sim.state.u[:] = rng.normal(scale=1e-3 * l, size=sim.state.u.shape)
    sim.state.v[:] = rng.normal(scale=10.0, size=sim.state.v.shape)
    break_bonds(sim.state.intact, sim.net.neighbour, broken)
    return sim


def as32(p):
    return p._replace(u=p.u.astype(np.float32), v=p.v.astype(np.float32), f=p.f.astype(np.float32))


def kernels(sim):
    """name -> fn(p) of the per-step passes that read or write u, v, f."""
    b, springs, law, slots = sim.net.record, sim.net.spring_law, sim.stepper.law, sim.state.slots
    drive, ctl, dt = sim.stepper.drive.record(), sim.stepper.control, sim.dt_s
    h = 0.5 * dt / b.mass
    virial = np.zeros((0, 3))
    if springs.rotational:
        bond = ("rotational_forces", lambda p: kr.rotational_forces(p, b, springs, dt))
    else:
        bond = ("bond_forces", lambda p: kb.bond_forces(p, b))
    return dict(
        [
            bond,
            ("kick_drift", lambda p: ki.kick_drift(p, drive, 2 * h, ctl)),
            (
                "slot_contacts",
                lambda p: kc.slot_contacts(p, b, law, slots, virial, False, dt, False),
            ),
        ]
    )


def probe(n: float, law: str, threads: int, rounds: int, broken: float) -> list[dict]:
    numba.set_num_threads(threads)
    sim = scene(n, law, broken)
    p64 = sim.state.particles
    intact = p64.intact.copy()
    out = []
    for name, fn in kernels(sim).items():
        p32 = as32(p64)
        # one evaluation each from the same state: the force difference float32 makes
        for p in (p64, p32):
            p.intact[:] = intact
            p.f[:] = 0
            fn(p)
        if name != "kick_drift":
            scale = np.abs(p64.f).max()
            diff = float(np.abs(p32.f.astype(float) - p64.f).max() / scale)
        else:
            diff = float("nan")
        ratios, t64s, t32s = [], [], []
        for r in range(rounds):
            times = {}
            order = (("64", p64), ("32", p32))
            for which, p in order if r % 2 == 0 else order[::-1]:
                saved_u, saved_v = p.u.copy(), p.v.copy()
                times[which] = best_of(lambda fn=fn, p=p: fn(p))
                p.u[:], p.v[:] = saved_u, saved_v
                p.intact[:] = intact
            ratios.append(times["32"] / times["64"])
            t64s.append(times["64"])
            t32s.append(times["32"])
        rec = {
            "law": law,
            "kernel": name,
            "n_particles": sim.net.n,
            "threads": threads,
            "broken_fraction": broken,
            "best_f64_s": min(t64s),
            "best_f32_s": min(t32s),
            "ratio_f32_over_f64": ratios,
            "median_ratio": statistics.median(ratios),
            "max_force_diff_rel": diff,
        }
        print(json.dumps(rec), flush=True)
        out.append(rec)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=float, default=1e6)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--broken", type=float, default=0.3)
    ap.add_argument("--laws", nargs="+", default=["seed", "rotational"])
    ap.add_argument("--json", help="also write the records here (JSON lines)")
    args = ap.parse_args(argv)
    recs = []
    for law in args.laws:
        recs += probe(args.n, law, args.threads, args.rounds, args.broken)
    if args.json:
        with open(args.json, "w") as fh:
            for rec in recs:
                fh.write(json.dumps(rec) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""What inlining a per-particle helper into a parallel loop buys: the contacts of broken
bonds (kernels/contact.py ``slot_contacts``, whose helpers are inlined) against the same
loop calling the same helper compiled as a function of its own, alternating, in one
invocation, on the same damaged state.

    python scripts/studies/inline_probe.py [--n 3e5] [--threads 1] [--rounds 5]
        [--broken 0.3] [--json F]

The scene is float32_probe.py's (the benchmark's dense lattice, a random ``--broken``
fraction of the bonds broken at rest, a small random strain and random velocities); the
capped friction law, no spin. Prints per round the best-of-10 time of each and their
ratio, then the median, and checks that both give the same forces bit for bit (``same_forces``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numba
import numpy as np
from numba import prange

from lsmshock.kernels import contact as kc

sys.path.insert(0, str(Path(__file__).resolve().parent))
from float32_probe import best_of, scene  # noqa: E402

#: the same helper, compiled as a separate function (what kernels/contact.py had before)
slot_particle_called = numba.njit(cache=False, error_model="numpy")(kc._slot_particle.py_func)


@numba.njit(parallel=True, cache=False, error_model="numpy")
def slots_through_a_call(p, b, law, slots):
    """``slot_contacts`` (capped law, no virial, no advance) with its per-particle helper
    called, not inlined."""
    u, v, f, omega, intact = p.u, p.v, p.f, p.omega, p.intact
    intact0, nbr, dirs, spacing = b.intact0, b.nbr, b.dirs, b.spacing
    power, energy, stick = slots.power, slots.energy, slots.stick
    kn, mu, c_cap, kt = law.kn, law.mu, law.c_cap, law.kt
    virial = np.zeros((0, 3))
    for i in prange(u.shape[0]):
        lost = np.int64(intact0[i]) & ~np.int64(intact[i])
        if lost == 0:
            continue
        fx, fy, mz, pw, en = slot_particle_called(
            i, lost, u, v, omega, nbr, dirs, kn, mu, c_cap, spacing, virial, False, stick,
            kt, 0.0, False,
        )  # fmt: skip
        f[i, 0] += fx
        f[i, 1] += fy
        power[i] = pw
        energy[i] = en
    total = 0.0
    for i in range(power.shape[0]):
        total += power[i]
    return total


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=float, default=3e5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--broken", type=float, default=0.3)
    ap.add_argument("--json", help="also write the record here")
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    sim = scene(args.n, "seed", args.broken)
    b, law, slots, p = sim.net.record, sim.stepper.law, sim.state.slots, sim.state.particles
    capped = law._replace(kt=0.0)

    def inlined():
        p.f[:] = 0
        kc.slot_contacts(p, b, capped, slots, np.zeros((0, 3)), False, sim.dt_s, False)

    def called():
        p.f[:] = 0
        slots_through_a_call(p, b, capped, slots)

    inlined()
    f_inlined = p.f.copy()
    called()
    same = bool(np.array_equal(f_inlined, p.f))
    ratios, rows = [], []
    for r in range(args.rounds):
        order = [("inlined", inlined), ("called", called)]
        times = {name: best_of(fn) for name, fn in (order if r % 2 == 0 else order[::-1])}
        ratios.append(times["called"] / times["inlined"])
        rows.append(times)
        print(f"round {r + 1}: inlined {times['inlined'] * 1e3:.1f} ms, called "
              f"{times['called'] * 1e3:.1f} ms, ratio {ratios[-1]:.2f}", flush=True)  # fmt: skip
    rec = {
        "n_particles": sim.net.n,
        "threads": args.threads,
        "broken_fraction": args.broken,
        "rounds": rows,
        "ratio_called_over_inlined": ratios,
        "median_ratio": statistics.median(ratios),
        "same_forces": same,
    }
    print(json.dumps(rec))
    if args.json:
        Path(args.json).write_text(json.dumps(rec) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

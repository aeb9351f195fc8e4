"""Would one pass over the particles for the seed law's bonds and the contacts of its
broken bonds save the second pass's traffic? ``bond_forces`` then ``slot_contacts``
(kernels/bonds.py, kernels/contact.py: each reads u and the neighbour table of every
particle) against a fused kernel that does both per particle, timed on a run
directory's checkpoint, alternating.

    python scripts/studies/bond_slot_fusion_probe.py RUN_DIR [--threads 2] [--rounds 3]

Prints one JSON line per round: the best of 20 calls of each (ms) and the largest
difference of the fused kernel's forces from the two passes' (over the largest force:
the fused kernel lets LLVM contract the contacts' a b + c too, as the bond kernel does).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numba
import numpy as np
from numba import prange

from lsmshock.kernels import bonds as kb
from lsmshock.kernels import contact as kc
from lsmshock.kernels import njit
from lsmshock.workflows.run import simulation_at_checkpoint


@njit(parallel=True, contract=True)
def bond_slot_forces(p, b, law, slots, dt):
    """bond_forces, then per particle the contacts of its broken slots (capped law, no
    spin, no virial), in blocks of SUM_BLOCK particles; returns the friction power."""
    u, v, f, intact = p.u, p.v, p.f, p.intact
    nbr, tri, thr2, uniform_thr = b.nbr, b.tri, b.thr2, b.uniform_thr
    blocks, knks, dirs, intact0 = b.blocks, b.knks, b.dirs, b.intact0
    power, energy, stick = slots.power, slots.energy, slots.stick
    omega, virial = p.omega, np.zeros((1, 3))
    kn, mu, c_cap, kt, spacing = law.kn, law.mu, law.c_cap, law.kt, b.spacing
    n = u.shape[0]
    nblk = (n + kc.SUM_BLOCK - 1) // kc.SUM_BLOCK
    partial = np.empty(nblk)
    for blk in prange(nblk):
        block_power = 0.0
        for i in range(blk * kc.SUM_BLOCK, min(n, (blk + 1) * kc.SUM_BLOCK)):
            fx = 0.0
            fy = 0.0
            bits = intact[i]
            uix = u[i, 0]
            uiy = u[i, 1]
            for k in range(6):
                if (bits >> k) & 1:
                    j = nbr[i, k]
                    dx = u[j, 0] - uix
                    dy = u[j, 1] - uiy
                    m = tri[i, k]
                    nx = dirs[k, 0]
                    ny = dirs[k, 1]
                    dn = dx * nx + dy * ny
                    ds = dy * nx - dx * ny
                    dnp = max(dn, 0.0)
                    energy2 = knks[k, m, 0] * dnp * dnp + knks[k, m, 1] * ds * ds
                    t2 = thr2[0, 0] if uniform_thr else thr2[i, k]
                    if energy2 >= t2:
                        bits &= ~np.uint8(1 << k)
                    else:
                        fx += blocks[k, m, 0, 0] * dx + blocks[k, m, 0, 1] * dy
                        fy += blocks[k, m, 1, 0] * dx + blocks[k, m, 1, 1] * dy
            intact[i] = bits
            lost = np.int64(intact0[i]) & ~np.int64(bits)
            if lost != 0:
                cx, cy, mz, pw, en = kc._slot_particle(
                    i, lost, u, v, omega, nbr, dirs, kn, mu, c_cap, spacing, virial,
                    False, stick, kt, dt, True,
                )  # fmt: skip
                fx += cx
                fy += cy
                power[i] = pw
                energy[i] = en
                block_power += pw
            f[i, 0] = fx
            f[i, 1] = fy
        partial[blk] = block_power
    total = 0.0
    for blk in range(nblk):
        total += partial[blk]
    return total


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    sim = simulation_at_checkpoint(args.run_dir)
    state = sim.state.copy()
    law, bonds, dt = sim.stepper.law, sim.net.record, sim.dt_s
    if sim.net.rotational:
        raise SystemExit("the probe fuses the seed law's bond kernel")
    p = state.particles
    slots = state.slots

    def two_passes():
        kb.bond_forces(p, bonds)
        return kc.slot_contacts(p, bonds, law, slots, np.zeros((1, 3)), False, dt, True)

    def fused():
        return bond_slot_forces(p, bonds, law, slots, dt)

    two_passes()  # breaks what breaks at this state, so that every call does the same
    two_passes()
    f_two = p.f.copy()
    fused()
    scale = float(np.abs(f_two).max())
    rel = float(np.abs(p.f - f_two).max() / scale)
    same = bool(np.array_equal(p.f, f_two))

    def best_ms(fn) -> float:
        times = []
        for _ in range(20):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return 1e3 * min(times)

    lost = bonds.intact0 & ~state.intact
    for r in range(args.rounds):
        rec = {"round": r + 1, "threads": args.threads, "same_bits": same, "rel_diff": rel}
        rec["damaged_particles"] = int(np.count_nonzero(lost))
        rec["two_passes_ms"] = best_ms(two_passes)
        rec["fused_ms"] = best_ms(fused)
        print(json.dumps(rec), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

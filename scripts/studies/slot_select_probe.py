"""Where do the contacts of broken bonds (kernels/contact.py ``slot_contacts``) lose
their time: to mispredicted branches, to square roots and divisions, or to what the
general loop stores? On a run directory's checkpoint, alternating: ``slot_contacts`` as
shipped (its capped-law pass since 2026-12-24), its general pass (``_slot_pass``, the
only one before: virial and spring-slider stores in the per-slot loop), and three
variants specialised to the capped law without spin or virial: ``special``, the same
arithmetic and branches; ``select``, the same arithmetic with no data-dependent branch
(every slot of a damaged particle computed, the inactive ones' terms selected away); and
``cheap``, the same law with one square root and one division per touching slot instead
of two and three (the 2-D tangential velocity as the scalar w · t̂; other bits).

    python scripts/studies/slot_select_probe.py RUN_DIR [--threads 2] [--rounds 3]

Prints one JSON line per round: the best of 20 calls of each (ms), whether ``special``
and ``select`` give the shipped bits (forces, power, energy), and how far ``cheap`` is
from them (largest force difference over the largest force; relative differences of
the total power and energy).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numba
import numpy as np
from numba import prange

from lsmshock.kernels import contact as kc
from lsmshock.kernels import njit
from lsmshock.workflows.run import simulation_at_checkpoint


@njit(inline=True)
def _particle_select(i, lost, u, v, nbr, dirs, kn, mu, c_cap, spacing):
    """_slot_particle's capped law (no spin, no virial) with no branch on the data."""
    fx = 0.0
    fy = 0.0
    pw = 0.0
    en = 0.0
    l2 = spacing * spacing
    for k in range(6):
        j = max(nbr[i, k], 0)
        rx = spacing * dirs[k, 0] + (u[j, 0] - u[i, 0])
        ry = spacing * dirs[k, 1] + (u[j, 1] - u[i, 1])
        r2 = rx * rx + ry * ry
        on = (((lost >> k) & 1) == 1) & (r2 < l2) & (r2 > 0.0)
        r = math.sqrt(r2 if on else l2)
        nx = rx / r
        ny = ry / r
        fn = kn * (spacing - r)
        wx = v[j, 0] - v[i, 0]
        wy = v[j, 1] - v[i, 1]
        wn = wx * nx + wy * ny
        tx = wx - wn * nx
        ty = wy - wn * ny
        vt = math.sqrt(tx * tx + ty * ty)
        slip = (vt > 0.0) & (mu > 0.0)
        ft = min(mu * fn, c_cap * vt) / (vt if slip else 1.0)
        ft = ft if slip else 0.0
        px = -fn * nx + ft * tx
        py = -fn * ny + ft * ty
        fx += px if on else 0.0
        fy += py if on else 0.0
        pw += 0.5 * (ft * vt * vt) if on else 0.0
        en += 0.5 * (0.5 * kn * (spacing - r) ** 2) if on else 0.0
    return fx, fy, pw, en


@njit(inline=True)
def _particle_special(i, lost, u, v, nbr, dirs, kn, mu, c_cap, spacing):
    """The shipped arithmetic (``pair_force``'s) in a helper specialised like the other
    two: the capped law, no spin, no virial, no spring-slider branch."""
    fx = 0.0
    fy = 0.0
    pw = 0.0
    en = 0.0
    for k in range(6):
        if (lost >> k) & 1:
            j = nbr[i, k]
            rx = spacing * dirs[k, 0] + (u[j, 0] - u[i, 0])
            ry = spacing * dirs[k, 1] + (u[j, 1] - u[i, 1])
            r2 = rx * rx + ry * ry
            if r2 < spacing * spacing and r2 > 0.0:
                wx = v[j, 0] - v[i, 0]
                wy = v[j, 1] - v[i, 1]
                px, py, _, _, pp, pe = kc.pair_force(rx, ry, wx, wy, kn, mu, c_cap, spacing)
                pw += 0.5 * pp
                en += 0.5 * pe
                fx += px
                fy += py
    return fx, fy, pw, en


@njit(inline=True)
def _particle_cheap(i, lost, u, v, nbr, dirs, kn, mu, c_cap, spacing):
    """The same law with one square root and one division per touching slot: 1/r once,
    and the tangential relative velocity as the scalar w · t̂, t̂ = (−n_y, n_x) (not the
    same bits: another rounding of the same formula)."""
    fx = 0.0
    fy = 0.0
    pw = 0.0
    en = 0.0
    l2 = spacing * spacing
    for k in range(6):
        if (lost >> k) & 1:
            j = nbr[i, k]
            rx = spacing * dirs[k, 0] + (u[j, 0] - u[i, 0])
            ry = spacing * dirs[k, 1] + (u[j, 1] - u[i, 1])
            r2 = rx * rx + ry * ry
            if r2 < l2 and r2 > 0.0:
                r = math.sqrt(r2)
                inv = 1.0 / r
                nx = rx * inv
                ny = ry * inv
                gap = spacing - r
                fn = kn * gap
                wt = (v[j, 1] - v[i, 1]) * nx - (v[j, 0] - v[i, 0]) * ny
                ft = min(mu * fn, c_cap * abs(wt))
                ft = ft if wt >= 0.0 else -ft
                fx += -fn * nx - ft * ny
                fy += -fn * ny + ft * nx
                pw += 0.5 * ft * wt
                en += 0.25 * kn * gap * gap
    return fx, fy, pw, en


def block_pass(particle):
    """A slot_contacts-like parallel pass (blocks of SUM_BLOCK particles, the friction
    power summed per block) around one of the per-particle variants above."""

    @numba.njit(parallel=True)  # not cached: a closure over ``particle``
    def kernel(p, b, law, slots):
        u, v, f, intact, intact0 = p.u, p.v, p.f, p.intact, b.intact0
        power, energy = slots.power, slots.energy  # never write through a field in prange
        n = u.shape[0]
        blocks = (n + kc.SUM_BLOCK - 1) // kc.SUM_BLOCK
        partial = np.empty(blocks)
        for blk in prange(blocks):
            block_power = 0.0
            for i in range(blk * kc.SUM_BLOCK, min(n, (blk + 1) * kc.SUM_BLOCK)):
                lost = np.int64(intact0[i]) & ~np.int64(intact[i])
                if lost == 0:
                    continue
                fx, fy, pw, en = particle(
                    i, lost, u, v, b.nbr, b.dirs, law.kn, law.mu, law.c_cap, b.spacing
                )
                f[i, 0] += fx
                f[i, 1] += fy
                power[i] = pw
                energy[i] = en
                block_power += pw
            partial[blk] = block_power
        total = 0.0
        for blk in range(blocks):
            total += partial[blk]
        return total

    return kernel


slot_cheap = block_pass(_particle_cheap)
slot_special = block_pass(_particle_special)
slot_select = block_pass(_particle_select)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    sim = simulation_at_checkpoint(args.run_dir)
    state = sim.state.copy()
    law, bonds = sim.stepper.law, sim.net.record
    if law.kt > 0 or state.omega.shape[0] > 0:
        raise SystemExit("the probe's variant is the capped law without spin (seed law runs)")

    def outputs():
        return state.particles._replace(f=np.zeros_like(state.u)), state.slots._replace(
            power=np.zeros(sim.net.n), energy=np.zeros(sim.net.n)
        )

    def shipped(p, s):
        return kc.slot_contacts(p, bonds, law, s, np.zeros((1, 3)), False, sim.dt_s, False)

    def general(p, s):  # the pass every call took before the capped one (2026-12-24)
        return kc._slot_pass(p, bonds, law, s, np.zeros((1, 3)), False, sim.dt_s, False)

    def variant(p, s):
        return slot_select(p, bonds, law, s)

    def cheap(p, s):
        return slot_cheap(p, bonds, law, s)

    def special(p, s):
        return slot_special(p, bonds, law, s)

    def best_ms(fn) -> float:
        times = []
        for _ in range(20):
            p, s = outputs()
            t0 = time.perf_counter()
            fn(p, s)
            times.append(time.perf_counter() - t0)
        return 1e3 * min(times)

    (pa, sa), (pb, sb) = outputs(), outputs()
    ta, tb = shipped(pa, sa), variant(pb, sb)
    pd_, sd = outputs()
    td = special(pd_, sd)
    same_special = bool(
        ta == td
        and np.array_equal(pa.f, pd_.f)
        and np.array_equal(sa.power, sd.power)
        and np.array_equal(sa.energy, sd.energy)
    )
    same = bool(
        ta == tb
        and np.array_equal(pa.f, pb.f)
        and np.array_equal(sa.power, sb.power)
        and np.array_equal(sa.energy, sb.energy)
    )
    pc, sc = outputs()
    tc = cheap(pc, sc)
    scale = np.abs(pa.f).max()
    cheap_rel = {
        "force": float(np.abs(pc.f - pa.f).max() / scale),
        "power": float(abs(tc - ta) / abs(ta)),
        "energy": float(abs(sc.energy.sum() - sa.energy.sum()) / sa.energy.sum()),
    }
    lost = bonds.intact0 & ~state.intact
    for r in range(args.rounds):
        rec = {"round": r + 1, "threads": args.threads, "same_bits": same}
        rec["special_same_bits"] = same_special
        rec["damaged_particles"] = int(np.count_nonzero(lost))
        rec["cheap_rel_diff"] = cheap_rel
        rec["shipped_ms"] = best_ms(shipped)
        rec["general_pass_ms"] = best_ms(general)
        rec["select_ms"] = best_ms(variant)
        rec["cheap_ms"] = best_ms(cheap)
        rec["special_ms"] = best_ms(special)
        print(json.dumps(rec), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

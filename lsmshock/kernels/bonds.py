"""Seed-law bond forces with the fracture check, gathered per particle (docs/model.md §3a, §4).

For slot k of particle i with neighbour j and d = u_j − u_i (m):

    f_i += S[k, m] d                               (N)
    δn = d · n_k,  δs = d · s_k,  s_k = n_k rotated by +90°
    U = ½ kn ⟨δn⟩₊² + ½ ks δs²                     (J)

and the bond breaks for good when U ≥ U_s (its slot bit is cleared and it carries no
force from that step on). The kernel takes 2 U_s (``thr2``) and tests 2U ≥ 2 U_s, the
same test bit for bit (doubling is exact in floating point) without the two halvings.
Both ends compute U with bitwise-equal operands (n_{k+3} = −n_k,
kn/ks copied), so they agree without talking to each other; with FMA contraction too,
since each fused a b + c sees the same a b and c at both ends.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from lsmshock.kernels import njit


@njit(parallel=True, contract=True)
def bond_forces(p, b):
    """Write bond forces into ``p.f`` (n, 2); clear the ``p.intact`` bits of bonds that
    break. ``p``: Particles, ``b``: Bonds (``b.thr2``: twice the thresholds, 2 U_s (J),
    per slot (n, 6) or (1, 1) if ``b.uniform_thr``)."""
    u = p.u
    f = p.f
    intact = p.intact
    nbr = b.nbr
    tri = b.tri
    thr2 = b.thr2
    uniform_thr = b.uniform_thr
    blocks = b.blocks
    knks = b.knks
    dirs = b.dirs
    n = u.shape[0]
    for i in prange(n):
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
                energy2 = knks[k, m, 0] * dnp * dnp + knks[k, m, 1] * ds * ds  # 2 U
                t2 = thr2[0, 0] if uniform_thr else thr2[i, k]
                if energy2 >= t2:
                    bits &= ~np.uint8(1 << k)
                else:
                    fx += blocks[k, m, 0, 0] * dx + blocks[k, m, 0, 1] * dy
                    fy += blocks[k, m, 1, 0] * dx + blocks[k, m, 1, 1] * dy
        f[i, 0] = fx
        f[i, 1] = fy
        intact[i] = bits


@njit(parallel=True)
def bond_energy(p, b, out):
    """e_i = −½ u_i · Σ_k S[k, m] (u_j − u_i) over intact slots into ``out`` (n,) (J):
    Σ_i e_i = ½ uᵀ K u, the elastic energy, while K is symmetric (docs/model.md §3a). Per
    particle, so a serial sum of ``out`` rounds the same for any thread count."""
    u = p.u
    intact = p.intact
    nbr = b.nbr
    tri = b.tri
    blocks = b.blocks
    for i in prange(u.shape[0]):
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
                fx += blocks[k, m, 0, 0] * dx + blocks[k, m, 0, 1] * dy
                fy += blocks[k, m, 1, 0] * dx + blocks[k, m, 1, 1] * dy
        out[i] = -0.5 * (uix * fx + uiy * fy)


@njit(parallel=True)
def count_broken_slots(intact0, intact):
    """Slots broken since the start, Σ popcount(intact0 & ~intact) (2 per bond; an
    integer sum, so the same for any thread count)."""
    total = 0
    for i in prange(intact.shape[0]):
        lost = np.int64(intact0[i]) & ~np.int64(intact[i])
        c = 0
        while lost:
            lost &= lost - 1
            c += 1
        total += c
    return total


@njit(parallel=True)
def bond_virial(p, b, out):
    """Σ_j r_ij ⊗ f_ij per particle over intact bonds, as (xx, yy, xy) in ``out`` (n, 3),
    r_ij = l n_k + u_j − u_i the current bond vector (N m). No fracture check here."""
    u = p.u
    intact = p.intact
    nbr = b.nbr
    tri = b.tri
    blocks = b.blocks
    dirs = b.dirs
    spacing = b.spacing
    n = u.shape[0]
    for i in prange(n):
        sxx = 0.0
        syy = 0.0
        sxy = 0.0
        bits = intact[i]
        for k in range(6):
            if (bits >> k) & 1:
                j = nbr[i, k]
                dx = u[j, 0] - u[i, 0]
                dy = u[j, 1] - u[i, 1]
                m = tri[i, k]
                fx = blocks[k, m, 0, 0] * dx + blocks[k, m, 0, 1] * dy
                fy = blocks[k, m, 1, 0] * dx + blocks[k, m, 1, 1] * dy
                rx = spacing * dirs[k, 0] + dx
                ry = spacing * dirs[k, 1] + dy
                sxx += rx * fx
                syy += ry * fy
                sxy += 0.5 * (rx * fy + ry * fx)
        out[i, 0] = sxx
        out[i, 1] = syy
        out[i, 2] = sxy


@njit(parallel=True)
def count_broken_bonds(intact0, intact, nbr, bond_id, bond_class):
    """(broken bonds, broken grain-boundary bonds), each bond counted at its lower end."""
    total = 0
    gb = 0
    for i in prange(intact.shape[0]):
        lost = intact0[i] & ~intact[i]
        t = 0
        g = 0
        if lost:
            for k in range(6):
                if (lost >> k) & 1 and nbr[i, k] > i:
                    t += 1
                    if bond_class[bond_id[i, k]] != 0:
                        g += 1
        total += t
        gb += g
    return total, gb

"""The seed law's element stress correction, per particle, in parallel (lsmshock/element_stress.py
says what it is and why; docs/model.md §8a).

Per intact lattice triangle T (all three bonds hold), corners c = 0, 1, 2:

    w_c = 2 t (A_T / 3) τ_T − Σ_{k ∈ the two slots of c along T} sym(r_k ⊗ S_{k,T} d_k),

τ_T = sym(P Fᵀ) of the linear law P = C ε(H_T) (H_T the constant-strain triangle's
displacement gradient), d_k = u_j − u_c, r_k = l n_k + d_k, S_{k,T} the bond's block
with that triangle alone. Each particle gathers the w of the six triangles it is a corner
of, in a fixed order (up triangles as corner 0, 1, 2, then down ones), so no two threads
write one particle and the result does not depend on the thread count; a triangle's τ
is computed at each of its corners (three times, instead of a scatter that two threads
could write at once).

Triangles: "up" (o, n_0(o), n_1(o)) and "down" (o, n_5(o), n_0(o)), o its corner 0. Corner
c of a kind reaches its two triangle neighbours through slots base[c] (left) and
base[c] + 1 (right): up (0, 2, 4), down (5, 1, 3). Particle i is corner c of the
triangle of kind K owned by o = i (c = 0) or o = nbr[i, OWNER[K][c]].
"""

from __future__ import annotations

import numpy as np
from numba import prange

from lsmshock.kernels import njit
from lsmshock.springs import TRI_LEFT, TRI_RIGHT  # the tri-mask bits

#: per kind (up, down): the owner's slots to corners 1 and 2, the base slot of each corner,
#: the slot from corner c back to the owner (corner 0 itself: -1), the owner's tri bit
KIND_SLOTS = np.array([[0, 1], [5, 0]], np.int64)
KIND_BASE = np.array([[0, 2, 4], [5, 1, 3]], np.int64)
KIND_OWNER = np.array([[-1, 3, 4], [-1, 2, 3]], np.int64)
KIND_BIT = np.array([TRI_LEFT, TRI_RIGHT], np.int64)


@njit(parallel=True)
def element_correction(u, intact, nbr, tri, blocks, dirs, spacing, thickness, lam, mu, out):
    """Write into ``out`` (n, 3) the correction (N m; xx, yy, xy) to add to the seed law's
    bond virial so that it gives the element stress of every intact triangle (module
    docstring). ``u`` (n, 2) m, ``intact`` (n,) u1, ``nbr`` (n, 6), ``tri`` (n, 6) tri
    masks, ``blocks`` (6, 4, 2, 2) N/m, ``dirs`` (6, 2), ``spacing`` l (m),
    ``thickness`` t (m), ``lam``, ``mu`` the elements' Lamé constants (Pa)."""
    n = u.shape[0]
    for i in prange(n):
        wxx = 0.0
        wyy = 0.0
        wxy = 0.0
        for kind in range(2):
            for c in range(3):
                o = np.int64(i) if c == 0 else np.int64(nbr[i, KIND_OWNER[kind, c]])
                if o < 0 or not (np.int64(tri[o, 0]) & KIND_BIT[kind]):
                    continue
                a = np.int64(nbr[o, KIND_SLOTS[kind, 0]])
                b = np.int64(nbr[o, KIND_SLOTS[kind, 1]])
                corners = (o, a, b)
                whole = True
                for q in range(3):
                    if not (np.int64(intact[corners[q]]) >> KIND_BASE[kind, q]) & 1:
                        whole = False
                if not whole:
                    continue
                txx, tyy, txy, area = _triangle_stress(u, dirs, spacing, o, a, b, kind, lam, mu)
                scale = 2.0 * thickness * area / 3.0
                wc_xx = scale * txx
                wc_yy = scale * tyy
                wc_xy = scale * txy
                ci = corners[c]
                for side in range(2):
                    k = (KIND_BASE[kind, c] + side) % 6
                    mask = TRI_LEFT if side == 0 else TRI_RIGHT
                    j = nbr[ci, k]
                    dx = u[j, 0] - u[ci, 0]
                    dy = u[j, 1] - u[ci, 1]
                    fx = dx * blocks[k, mask, 0, 0] + dy * blocks[k, mask, 0, 1]
                    fy = dx * blocks[k, mask, 1, 0] + dy * blocks[k, mask, 1, 1]
                    rx = spacing * dirs[k, 0] + dx
                    ry = spacing * dirs[k, 1] + dy
                    wc_xx = wc_xx - rx * fx
                    wc_yy = wc_yy - ry * fy
                    wc_xy = wc_xy - 0.5 * (rx * fy + ry * fx)
                wxx += wc_xx
                wyy += wc_yy
                wxy += wc_xy
        out[i, 0] = wxx
        out[i, 1] = wyy
        out[i, 2] = wxy


@njit(inline=True)
def _triangle_stress(u, dirs, spacing, o, a, b, kind, lam, mu):
    """(τ_xx, τ_yy, τ_xy) (Pa) and reference area A_T (m²) of the triangle (o, a, b) of
    ``kind``: H from the constant-strain triangle, τ = sym(P Fᵀ), P = C sym(H)."""
    k_a = KIND_SLOTS[kind, 0]
    k_b = KIND_SLOTS[kind, 1]
    x1 = spacing * dirs[k_a, 0]
    y1 = spacing * dirs[k_a, 1]
    x2 = spacing * dirs[k_b, 0]
    y2 = spacing * dirs[k_b, 1]
    area2 = x1 * y2 - x2 * y1  # corner 0 at the origin
    bx0 = (y1 - y2) / area2
    bx1 = y2 / area2
    bx2 = -y1 / area2
    by0 = (x2 - x1) / area2
    by1 = -x2 / area2
    by2 = x1 / area2
    hxx = u[o, 0] * bx0 + u[a, 0] * bx1 + u[b, 0] * bx2  # ∂u_x/∂x
    hxy = u[o, 0] * by0 + u[a, 0] * by1 + u[b, 0] * by2  # ∂u_x/∂y
    hyx = u[o, 1] * bx0 + u[a, 1] * bx1 + u[b, 1] * bx2
    hyy = u[o, 1] * by0 + u[a, 1] * by1 + u[b, 1] * by2
    exy = 0.5 * (hxy + hyx)
    pxx = (lam + 2.0 * mu) * hxx + lam * hyy
    pyy = lam * hxx + (lam + 2.0 * mu) * hyy
    pxy = 2.0 * mu * exy
    fxx = 1.0 + hxx
    fyy = 1.0 + hyy
    txx = pxx * fxx + pxy * hxy
    tyy = pxy * hyx + pyy * fyy
    txy = 0.5 * ((pxx * hyx + pxy * fyy) + (pxy * fxx + pyy * hxy))
    return txx, tyy, txy, 0.5 * abs(area2)

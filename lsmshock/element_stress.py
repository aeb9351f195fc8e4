"""The seed law's per-particle stress from its finite elements (docs/model.md §8a).

The seed network is linear-triangle FE elasticity on the lattice (docs/model.md §3a), but
its bond virial Σ_j r_ij ⊗ f_ij is not the FE stress: a triangle's off-diagonal blocks
are not symmetric, so splitting its nodal forces into bond forces moves stress between
the directions (under uniaxial strain σ_yy comes out (λ + μ) ε / 2 instead of λ ε). Here
every triangle whose three bonds are intact contributes its element stress instead,

    P_T = C ε_T,  ε_T = sym(H_T),  H_T = ∂u/∂X of the constant-strain triangle,
    τ_T = sym(P_T F_Tᵀ),  F_T = I + H_T,

the linear law's nominal stress P turned into the stress per reference area a virial
measures (the Kirchhoff stress, J times Cauchy's; the bond virial is that too, with its
current bond vectors), a third of its area A_T to each corner: σ_i = Σ_T τ_T A_T / (3 A),
A = √3 l² / 2 the particle's area (an interior particle has six triangles, 6 A_T / 3 =
A). Analysis' area averages over current x-bins then give Cauchy's stress, which under
uniaxial strain is P_xx (σ = ρ0 c_L u_p behind a front). A triangle
with a broken bond is no element any more; what its remaining bonds still carry (their
blocks keep the triangle's share, springs.block_table) stays in the bond virial, as do
the contacts. Homogeneous strain of an intact lattice then gives the continuum's stress
exactly (C ε, turned as above), at any strain, where the bond virial does not.

Each lattice triangle is enumerated once, at the corner i for which it is the "up"
triangle (i, n_0, n_1) or the "down" triangle (i, n_5, n_0); each corner c of a triangle
reaches the other two through its slots k_c (the triangle is its left one) and k_c + 1
(its right one): up (i, 0), (n_0, 2), (n_1, 4); down (i, 5), (n_5, 1), (n_0, 3).
"""

from __future__ import annotations

import numpy as np

from lsmshock.network import Network
from lsmshock.springs import TRI_LEFT, TRI_RIGHT, lame

#: per triangle kind: (first corner's slot to the second corner, base slots of corners)
_KINDS = {"up": (0, 1, (0, 2, 4)), "down": (5, 0, (5, 1, 3))}


def _corners(net: Network, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """The corners (m, 3) of the triangles of this kind that exist in the network and the
    corner-relative reference positions (3, 2) (m)."""
    k_a, k_b, _ = _KINDS[kind]
    bit = TRI_LEFT if kind == "up" else TRI_RIGHT
    i = np.flatnonzero(net.tri_mask[:, 0] & bit)
    a, b = net.neighbour[i, k_a], net.neighbour[i, k_b]
    x = np.zeros((3, 2))
    x[1], x[2] = net.spacing_m * net.directions[k_a], net.spacing_m * net.directions[k_b]
    return np.column_stack([i, a, b]).astype(np.int64), x


def _gradient(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(m, 2, 2) displacement gradients ∂u_a/∂X_b of constant-strain triangles with
    reference corners ``x`` (3, 2) and corner displacements ``u`` (m, 3, 2)."""
    (x0, y0), (x1, y1), (x2, y2) = x
    area2 = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    bx = np.array([y1 - y2, y2 - y0, y0 - y1]) / area2  # ∂N_a/∂x
    by = np.array([x2 - x1, x0 - x2, x1 - x0]) / area2  # ∂N_a/∂y
    dx = np.einsum("mca,c->ma", u, bx)  # ∂u_a/∂x
    dy = np.einsum("mca,c->ma", u, by)  # ∂u_a/∂y
    return np.stack([dx, dy], axis=2)  # [m, component a, derivative b]


def kirchhoff(h: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """(m, 3) sym(P Fᵀ) (xx, yy, xy) of the linear law P = C ε, ε = sym(H), F = I + H
    (Pa): the stress per reference area that a virial measures (it is the Cauchy stress
    times J; analysis' area averages over current bins make it Cauchy's)."""
    exx, eyy = h[:, 0, 0], h[:, 1, 1]
    exy = 0.5 * (h[:, 0, 1] + h[:, 1, 0])
    pxx = (lam + 2 * mu) * exx + lam * eyy
    pyy = lam * exx + (lam + 2 * mu) * eyy
    pxy = 2 * mu * exy
    fxx, fxy, fyx, fyy = 1 + h[:, 0, 0], h[:, 0, 1], h[:, 1, 0], 1 + h[:, 1, 1]
    txx = pxx * fxx + pxy * fxy
    tyy = pxy * fyx + pyy * fyy
    txy = 0.5 * ((pxx * fyx + pxy * fyy) + (pxy * fxx + pyy * fxy))
    return np.column_stack([txx, tyy, txy])


def element_correction(net: Network, u: np.ndarray, intact: np.ndarray, lam_mu) -> np.ndarray:
    """(n, 3) to add to the bond virial Σ_j r_ij ⊗ f_ij (N m, xx, yy, xy) of the seed law
    so that, over 2 A t, it gives the element stress of every intact triangle: per
    corner, + 2 t (A_T / 3) τ_T, − the triangle's share of its two bonds' virial
    (sym(r ⊗ S_T (u_j − u_c)), r the current bond vector, as kernels/bonds.bond_virial).
    ``lam_mu`` the Lamé constants (Pa) of the elements."""
    lam, mu = lam_mu
    t, l = net.thickness_m, net.spacing_m
    out = np.zeros((net.n, 3))
    bits = intact.astype(np.int64)
    for kind, (_, _, base) in _KINDS.items():
        tri, x = _corners(net, kind)
        if not len(tri):
            continue
        # intact now: each of the three bonds once, at the corner whose slot k_c reaches on
        whole = np.ones(len(tri), bool)
        for c in range(3):
            whole &= ((bits[tri[:, c]] >> base[c]) & 1).astype(bool)
        tri = tri[whole]
        sig = kirchhoff(_gradient(x, u[tri]), lam, mu)
        (ax, ay), (bx, by) = x[1] - x[0], x[2] - x[0]
        area = 0.5 * abs(ax * by - ay * bx)
        for c in range(3):
            ci = tri[:, c]
            w = 2 * t * area / 3 * sig
            for k, side in ((base[c], TRI_LEFT), ((base[c] + 1) % 6, TRI_RIGHT)):
                j = net.neighbour[ci, k]
                d = u[j] - u[ci]
                f = d @ net.blocks[k, side].T  # the triangle's share of the force on c
                r = l * net.directions[k] + d
                w = w - np.column_stack(
                    [r[:, 0] * f[:, 0], r[:, 1] * f[:, 1],
                     0.5 * (r[:, 0] * f[:, 1] + r[:, 1] * f[:, 0])]
                )  # fmt: skip
            np.add.at(out, ci, w)
    return out


def seed_lame(cfg) -> tuple[float, float]:
    """The Lamé constants of the seed law's elements (Pa)."""
    m = cfg.material
    return lame(m.youngs_modulus_pa, m.shear_modulus_pa, cfg.model.plane)

"""The "seed" spring law: per-bond 2x2 stiffness blocks mapped from linear-triangle FE.

Every lattice triangle whose three bonds exist is a constant-strain (CST) element of
thickness t. The element stiffness ``K_e = t A Bᵀ D B`` (D: plane stress or plane
strain) contributes to the off-diagonal block ``K_ij`` of every edge; a bond's block is
the sum over its (one or two) triangles. The force on i is then

    f_i = Σ_j S_ij (u_j − u_i),   S_ij = −K_ij   (N/m),

which equals ``−K u`` of the FE model exactly, free surfaces and void rims included
(docs/model.md §3a). For an interior bond S is diagonal in the bond frame with

    kn = t (3λ + 5μ) / (2√3),   ks = t (μ − λ) / (2√3).

On the triangular lattice every triangle is equilateral, so the blocks depend only on
the bond direction k (angle 60° k) and on which of its two triangles exist: the "left"
one (i, n_k, n_{k+1}) and the "right" one (i, n_{k−1}, n_k). The table is built for
k = 0, 1, 2 and mirrored to k + 3 exactly (S → Sᵀ, n → −n), so the two ends of a bond
see bitwise-equal bond-frame energies.
"""

from __future__ import annotations

import math

import numpy as np

#: tri-mask bits of a slot: bit 0 the left triangle exists, bit 1 the right one
TRI_LEFT, TRI_RIGHT = 1, 2


def lame(youngs: float, shear: float, plane: str) -> tuple[float, float]:
    """(λ, μ) of the 2-D model: plane stress λ = Eν/(1−ν²), strain λ = Eν/((1+ν)(1−2ν))."""
    nu = youngs / (2 * shear) - 1
    if plane == "stress":
        return youngs * nu / (1 - nu * nu), shear
    return youngs * nu / ((1 + nu) * (1 - 2 * nu)), shear


def interior_constants(youngs: float, shear: float, thickness: float, plane: str):
    """Closed forms (kn, ks) of an interior bond, docs/model.md §3a (N/m)."""
    lam, mu = lame(youngs, shear, plane)
    return (
        thickness * (3 * lam + 5 * mu) / (2 * math.sqrt(3)),
        thickness * (mu - lam) / (2 * math.sqrt(3)),
    )


def rotational_constants(youngs: float, shear: float, thickness: float, plane: str):
    """(kn, ks) of the rotational law (N/m), docs/model.md §3b: the energy-equivalent
    constants of a co-rotational bond, kn = 2t(λ+μ)/√3, ks = 2t(μ−λ)/√3 (equal to
    kn_seed − ks_seed and 4 ks_seed). Derivation: under a homogeneous strain ε with the
    particles turning with the continuum, a bond along n takes δn = l n·ε·n and
    δs = l s·ε·n. With the lattice sums Σ_k (n·ε·n)² = (3/8)((tr ε)² + 2 ε:ε) and
    Σ_k (s·ε·n)² = (3/4) ε:ε − (3/8)(tr ε)² over the three bond directions of a particle
    (area √3 l²/2), the energy per area is (1/√3)[(3/8)(kn − ks)(tr ε)² + (3/4)(kn + ks)
    ε:ε]; equal to t (λ/2 (tr ε)² + μ ε:ε) when kn − ks = 4tλ/√3, kn + ks = 4tμ/√3."""
    lam, mu = lame(youngs, shear, plane)
    return (
        2 * thickness * (lam + mu) / math.sqrt(3),
        2 * thickness * (mu - lam) / math.sqrt(3),
    )


def directions() -> np.ndarray:
    """Unit vectors n_k at 60° k, (6, 2); n_{k+3} = −n_k exactly."""
    d = np.zeros((6, 2))
    for k in range(3):
        a = math.radians(60 * k)
        d[k] = (math.cos(a), math.sin(a))
        d[k + 3] = -d[k]
    d[np.abs(d) < 1e-15] = 0.0
    return d


def cst_stiffness(xy: np.ndarray, lam: float, mu: float, thickness: float) -> np.ndarray:
    """Element stiffness (6, 6) of a linear triangle with corners ``xy`` (3, 2), dofs
    ordered (x0, y0, x1, y1, x2, y2): ``K_e = t A Bᵀ D B``."""
    (x1, y1), (x2, y2), (x3, y3) = xy
    area2 = (x2 - x1) * (y3 - y1) - (x3 - x1) * (y2 - y1)
    b = np.array([y2 - y3, y3 - y1, y1 - y2]) / area2
    c = np.array([x3 - x2, x1 - x3, x2 - x1]) / area2
    bm = np.zeros((3, 6))
    bm[0, 0::2], bm[1, 1::2] = b, c
    bm[2, 0::2], bm[2, 1::2] = c, b
    d = np.array([[lam + 2 * mu, lam, 0.0], [lam, lam + 2 * mu, 0.0], [0.0, 0.0, mu]])
    return thickness * abs(area2) / 2 * bm.T @ d @ bm


def block_table(youngs: float, shear: float, thickness: float, plane: str) -> np.ndarray:
    """S blocks (6, 4, 2, 2) by direction k and tri-mask (0 none, 1 left, 2 right, 3 both).

    ``S[k, m] @ (u_j − u_i)`` is the force on i from its neighbour in direction k.
    """
    lam, mu = lame(youngs, shear, plane)
    n = directions()
    table = np.zeros((6, 4, 2, 2))
    for k in range(3):
        left = -cst_stiffness(np.array([[0, 0], n[k], n[(k + 1) % 6]]), lam, mu, thickness)
        right = -cst_stiffness(np.array([[0, 0], n[(k - 1) % 6], n[k]]), lam, mu, thickness)
        s_left, s_right = left[0:2, 2:4], right[0:2, 4:6]  # block (i, j=n_k)
        table[k, TRI_LEFT] = s_left
        table[k, TRI_RIGHT] = s_right
        table[k, TRI_LEFT | TRI_RIGHT] = s_left + s_right
        # from j, the bond points back along k+3 and its left triangle is i's right one
        table[k + 3, TRI_LEFT] = s_right.T
        table[k + 3, TRI_RIGHT] = s_left.T
        table[k + 3, TRI_LEFT | TRI_RIGHT] = (s_left + s_right).T
    return table


def bond_frame_constants(table: np.ndarray) -> np.ndarray:
    """(kn, ks) per (k, mask), (6, 4, 2): the diagonal of S in the bond frame (n_k, s_k),
    s_k = n_k rotated by +90°. Entries for k + 3 are copies of those for k (bitwise)."""
    n = directions()
    out = np.zeros((6, 4, 2))
    for k in range(3):
        s = np.array([-n[k, 1], n[k, 0]])
        for m in range(4):
            out[k, m] = (n[k] @ table[k, m] @ n[k], s @ table[k, m] @ s)
    out[3:] = out[:3]
    return out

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

The sums run in kernels/element.py (each particle gathers its six triangles, in
parallel; about 1 s a frame in NumPy on the 718 279-particle scene, which
tests/reference.py keeps as the kernel's twin).
"""

from __future__ import annotations

import numpy as np

from lsmshock.kernels import element as ke
from lsmshock.network import Network
from lsmshock.springs import lame


def element_correction(net: Network, u: np.ndarray, intact: np.ndarray, lam_mu) -> np.ndarray:
    """(n, 3) to add to the bond virial Σ_j r_ij ⊗ f_ij (N m, xx, yy, xy) of the seed law
    so that, over 2 A t, it gives the element stress of every intact triangle: per
    corner, + 2 t (A_T / 3) τ_T, − the triangle's share of its two bonds' virial
    (sym(r ⊗ S_T (u_j − u_c)), r the current bond vector, as kernels/bonds.bond_virial).
    ``lam_mu`` the Lamé constants (Pa) of the elements. The kernel is
    kernels/element.py's; its NumPy twin, tests/reference.py's."""
    lam, mu = lam_mu
    out = np.empty((net.n, 3))
    ke.element_correction(
        u, intact, net.neighbour, net.tri_mask, net.blocks, net.directions, net.spacing_m,
        net.thickness_m, float(lam), float(mu), out,
    )  # fmt: skip
    return out


def seed_lame(cfg) -> tuple[float, float]:
    """The Lamé constants of the seed law's elements (Pa)."""
    m = cfg.material
    return lame(m.youngs_modulus_pa, m.shear_modulus_pa, cfg.model.plane)

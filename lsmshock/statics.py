"""Quasi-static tests of a network: the sparse stiffness matrix and a uniaxial tension test.

The seed network is linear, and the rotational one is at small strain (its Hessian at
the reference state, three dofs a particle), so the static response is one sparse solve of
``K u = 0`` with the loaded degrees of freedom prescribed (no damping, no dynamic
relaxation to converge). ``K`` is assembled from the slot blocks: ``K_ij = −S_ij``,
``K_ii = Σ_j S_ij`` (``f = −K u``, see springs.py).

Young's modulus is measured as in the source's validation (§2.3): a block with free top
and bottom faces (the periodic wrap bonds cut), its left column held at u_x = 0 and its
right column moved to u_x = ε L, both free to slide in y; E = (F / (W t)) / ε_gauge
from the reaction F on the right column and the strain of the middle half, W the height
of the FE mesh (first to last row) under the seed law, and N rows x √3 l / 2 under the
rotational law (each particle stands for the area √3 l² / 2, as in its mass and its
stress; the free surfaces' bonds keep the bulk constants, so the first and last rows
are whole rows). The seed network's bond virial is not the FE stress (under uniaxial
strain its σ_yy is (λ + μ)/2 ε instead of λ ε: a triangle's nodal forces split into bond
forces non-uniquely); observables.stress uses the element stress instead
(element_stress.py).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lsmshock.config import Config
from lsmshock.network import Network, build_network
from lsmshock.sample import Sample


def dofs(net: Network) -> int:
    """Degrees of freedom per particle: (x, y), and θ under the rotational law."""
    return 3 if net.rotational else 2


def stiffness_matrix(net: Network, intact: np.ndarray | None = None) -> sp.csr_matrix:
    """K (dn x dn, N/m; N m/rad for θ rows and columns) of the intact slots at the
    reference state, with f = −K u; d = dofs(net), particle i's dofs d i + (0, 1[, 2])."""
    bits = net.intact0 if intact is None else intact
    i, k = np.nonzero(((bits[:, None] >> np.arange(6, dtype=np.uint8)) & 1).astype(bool))
    j = net.neighbour[i, k].astype(np.int64)
    if net.rotational:
        return _rotational_stiffness(net, i, j, k)
    s = net.blocks[k, net.tri_mask[i, k]]  # (m, 2, 2)
    rows, cols, vals = [], [], []
    for a in range(2):
        for b in range(2):
            rows += [2 * i + a, 2 * i + a]
            cols += [2 * j + b, 2 * i + b]
            vals += [-s[:, a, b], s[:, a, b]]
    n2 = 2 * net.n
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n2, n2)
    )


def bond_hessians(net: Network, i: np.ndarray, k: np.ndarray) -> np.ndarray:
    """The rotational law's Hessian at the reference state (kernels/rotational.py) of the
    bonds in slots ``k`` of particles ``i``, (m, 6, 6) over (u_i, θ_i, u_j, θ_j):
    kn g_n g_nᵀ + ks g_s g_sᵀ + kb g_b g_bᵀ, g_n = (−n, 0, n, 0), g_s = (−s, −l/2, s,
    −l/2), g_b = (0, −1, 0, 1) (N/m, N/rad, N m/rad)."""
    l, law = net.spacing_m, net.spring_law
    nv = net.directions[k]  # (m, 2)
    sv = np.stack([-nv[:, 1], nv[:, 0]], axis=1)
    m = len(i)
    zero, half = np.zeros(m), np.full(m, -l / 2)
    g_n = np.column_stack([-nv, zero, nv, zero])
    g_s = np.column_stack([-sv, half, sv, half])
    g_b = np.column_stack([zero, zero, -np.ones(m), zero, zero, np.ones(m)])
    return (
        law.kn * g_n[:, :, None] * g_n[:, None, :]
        + law.ks * g_s[:, :, None] * g_s[:, None, :]
        + law.kb * g_b[:, :, None] * g_b[:, None, :]
    )


def _rotational_stiffness(net: Network, i, j, k) -> sp.csr_matrix:
    """K of the rotational law from :func:`bond_hessians`: each slot adds its own
    particle's three rows (the bond's other slot adds the other end's)."""
    h = bond_hessians(net, i, k)
    m = len(i)
    idx = np.column_stack([3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2])
    rows = np.repeat(idx[:, :3], 6, axis=1)  # row a of self, for each of 6 columns
    cols = np.tile(idx, (1, 3))
    vals = h[:, :3, :].reshape(m, 18)
    n3 = 3 * net.n
    return sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(n3, n3))


def without_wrap_bonds(sample: Sample) -> Sample:
    """The same sample with the bonds across the periodic y boundary removed."""
    dy = sample.position_m[sample.bonds[:, 1], 1] - sample.position_m[sample.bonds[:, 0], 1]
    keep = np.abs(dy) < sample.width_m / 2
    return dataclasses.replace(
        sample,
        bonds=sample.bonds[keep],
        bond_class=sample.bond_class[keep],
        bond_threshold_j=sample.bond_threshold_j[keep],
    )


def uniaxial_tension(sample: Sample, cfg: Config, strain: float) -> dict:
    """Static uniaxial-stress test at ``strain`` (ε_xx, tension > 0) of the sample region.

    Returns ``youngs_modulus_pa`` (σ over the gauge strain of the middle half),
    ``poisson_ratio``, ``gauge_strain``, ``stress_pa``, ``reaction_n``, ``u`` (n, 2),
    ``theta`` (n,) under the rotational law (else None) and the ``network`` solved.
    In plane strain these are the in-plane E / (1 − ν²) and ν / (1 − ν).
    """
    s = without_wrap_bonds(sample)
    net = build_network(s, cfg)
    K = stiffness_matrix(net)
    d = dofs(net)  # the grips hold x only: y and θ are free
    x, y = s.position_m[:, 0], s.position_m[:, 1]
    left, right = s.lattice_col == s.lattice_col.min(), s.lattice_col == s.lattice_col.max()
    length = x[right].mean() - x[left].mean()
    fixed = np.concatenate([d * np.flatnonzero(left), d * np.flatnonzero(right)])
    u_fixed = np.concatenate([np.zeros(left.sum()), np.full(right.sum(), strain * length)])
    # pin one y dof against rigid sliding (the left column's first particle)
    fixed = np.append(fixed, d * np.flatnonzero(left)[0] + 1)
    u_fixed = np.append(u_fixed, 0.0)
    free = np.setdiff1d(np.arange(d * net.n), fixed)
    u = np.zeros(d * net.n)
    u[fixed] = u_fixed
    rhs = -K[free][:, fixed] @ u_fixed
    u[free] = spla.spsolve(K[free][:, free].tocsc(), rhs)
    f = -(K @ u)  # external force needed at each dof
    reaction = -float(f[d * np.flatnonzero(right)].sum())
    if net.rotational:  # particles of area √3 l² / 2 each: one row spacing per row
        height = (np.unique(s.lattice_row).size) * np.sqrt(3) / 2 * s.spacing_m
    else:  # the FE mesh spans the first to the last row
        height = y.max() - y.min()
    uu = u.reshape(-1, d)[:, :2]
    # gauge section: the middle half, away from the grips (as an extensometer would)
    mid = (x > x.min() + 0.25 * length) & (x < x.max() - 0.25 * length)
    gauge = np.polyfit(x[mid], uu[mid, 0], 1)[0]
    lateral = np.polyfit(y[mid], uu[mid, 1], 1)[0]
    sigma = reaction / (height * s.thickness_m)
    return {
        "youngs_modulus_pa": sigma / gauge,
        "poisson_ratio": -lateral / gauge,
        "gauge_strain": gauge,
        "stress_pa": sigma,
        "reaction_n": reaction,
        "u": uu,
        "theta": u.reshape(-1, d)[:, 2] if d == 3 else None,
        "network": net,
    }


def max_frequency(
    net: Network, free_dofs: np.ndarray | None = None, intact: np.ndarray | None = None
) -> float:
    """ω_max (rad/s): √(largest eigenvalue of K / m) over the free degrees of freedom
    (``free_dofs`` (dn,) bool; all when None), K of the ``intact`` slots (the symmetric
    part: the surface blocks' antisymmetric parts cancel in the assembly). The explicit
    scheme is stable for Δt < 2 / ω_max (docs/model.md §7)."""
    K = stiffness_matrix(net, intact)
    if net.rotational:  # mass-weighted: θ rows and columns over √I, the rest over √m
        w = np.tile([1.0, 1.0, np.sqrt(net.mass_kg / net.inertia_kg_m2)], net.n)
        K = sp.diags(w) @ K @ sp.diags(w)
    if free_dofs is not None:
        idx = np.flatnonzero(free_dofs)
        K = K[idx][:, idx]
    K = 0.5 * (K + K.T)
    if K.shape[0] <= 2000:
        top = float(np.linalg.eigvalsh(K.toarray())[-1])
    else:
        top = float(spla.eigsh(K.tocsc(), k=1, which="LA", return_eigenvectors=False)[0])
    return float(np.sqrt(top / net.mass_kg))

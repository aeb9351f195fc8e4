"""The static half of the elastic validation (lsmshock.validation): the load-bearing part
of a porous sample and its quasi-static uniaxial stress with the sample kept periodic in
y, for both spring laws (docs/model.md §3, §9).

The seed law's network is FE elasticity on the lattice's triangles; the rotational law's
is its bond Hessian at the reference state (three dofs a particle, statics.py). Both are
linear at the validation's ±0.1 %, so each strain is one sparse solve.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

from lsmshock.config import Config
from lsmshock.network import Network, build_network
from lsmshock.sample import Sample
from lsmshock.sample.lattice import REGION_SAMPLE
from lsmshock.springs import TRI_LEFT, cst_stiffness, lame
from lsmshock.statics import bond_hessians, dofs, stiffness_matrix


def triangles(net) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The FE triangles of a network: ``corners`` (m, 3) sorted particle ids, once each,
    and the pairs of triangles that share a bond (``left``, ``right`` indices into
    ``corners``). A slot's left triangle is (i, n_k, n_k+1), its right one
    (i, n_k−1, n_k) (springs.py)."""
    nbr, tri = net.neighbour.astype(np.int64), net.tri_mask
    i = np.arange(len(nbr))
    faces, pairs = [], []
    for k in range(6):
        a, b, c = nbr[:, k], nbr[:, (k + 1) % 6], nbr[:, (k - 1) % 6]
        has = (tri[:, k] & TRI_LEFT) > 0
        faces.append(np.sort(np.column_stack([i[has], a[has], b[has]]), axis=1))
        both = tri[:, k] == 3
        pairs.append(
            (
                np.sort(np.column_stack([i[both], a[both], b[both]]), axis=1),
                np.sort(np.column_stack([i[both], c[both], a[both]]), axis=1),
            )
        )
    corners = np.unique(np.concatenate(faces), axis=0)
    if len(corners) == 0:
        return corners, np.zeros(0, np.int64), np.zeros(0, np.int64)
    span = int(corners.max()) + 1
    if span**3 >= 2**63:
        raise ValueError(f"{span} particles: too many for the int64 code of a triangle")

    def index(q: np.ndarray) -> np.ndarray:
        code = (corners[:, 0] * span + corners[:, 1]) * span + corners[:, 2]
        return np.searchsorted(code, (q[:, 0] * span + q[:, 1]) * span + q[:, 2])

    left = np.concatenate([index(lt) for lt, _ in pairs])
    right = np.concatenate([index(rt) for _, rt in pairs])
    return corners, left, right


def load_bearing(sample: Sample, cfg: Config) -> tuple[Sample, int]:
    """The sample without the particles that carry no load.

    Seed law: a thin ligament between two voids may hold particles that belong to no FE
    triangle (their bonds have no stiffness), or groups of triangles joined to the rest
    by a single corner (a hinge); the static stiffness matrix is then singular, and in
    the wave test such particles only rattle. Kept: the corners of the largest group of
    triangles joined edge to edge (periodic in y, as both tests see the sample).
    Rotational law: every bond is stiff in stretch, shear and bending (three constraints
    on a particle's three dofs), so one bond holds a particle; kept: the largest group of
    particles joined by bonds. Removed particles count as porosity. Returns the sample
    (porosity recomputed on the lattice) and the count removed.
    """
    net = build_network(sample, cfg)
    if net.rotational:
        graph = sp.coo_matrix(
            (np.ones(len(sample.bonds)), (sample.bonds[:, 0], sample.bonds[:, 1])),
            shape=(sample.n_particles, sample.n_particles),
        )
        _, label = connected_components(graph, directed=False)
        keep = label == np.argmax(np.bincount(label))
    else:
        corners, left, right = triangles(net)
        if len(corners) == 0:
            raise ValueError("the sample holds no FE triangle: nothing carries load")
        m = len(corners)
        graph = sp.coo_matrix((np.ones(len(left)), (left, right)), shape=(m, m))
        _, label = connected_components(graph, directed=False)
        keep = np.zeros(sample.n_particles, bool)
        keep[corners[label == np.argmax(np.bincount(label))].ravel()] = True
    removed = int(sample.n_particles - keep.sum())
    if removed == 0:
        return sample, 0
    return _subset(sample, keep), removed


def _subset(sample: Sample, keep: np.ndarray) -> Sample:
    """The sample restricted to the particles ``keep`` (bonds between kept ones)."""
    new_id = np.cumsum(keep) - 1
    b = sample.bonds
    ok = keep[b[:, 0]] & keep[b[:, 1]]
    n_sites = sample.n_rows * round(sample.length_m / sample.spacing_m)
    n_left = int(np.sum(keep & (sample.region == REGION_SAMPLE)))
    return replace(
        sample,
        position_m=sample.position_m[keep],
        region=sample.region[keep],
        lattice_row=sample.lattice_row[keep],
        lattice_col=sample.lattice_col[keep],
        grain_id=None if sample.grain_id is None else sample.grain_id[keep],
        bonds=new_id[b[ok]].astype(np.int32),
        bond_class=sample.bond_class[ok],
        bond_threshold_j=sample.bond_threshold_j[ok],
        porosity=1.0 - n_left / n_sites,
    )


def periodic_uniaxial_stress(sample: Sample, cfg: Config, strains: tuple[float, ...]) -> list[dict]:
    """Static uniaxial stress at each of ``strains`` (ε_xx) of a sample kept periodic in y.

    The end columns are gripped (u_x = 0 and ε L, free in y) as in
    ``statics.uniaxial_tension``, but the top and bottom are not cut free: the sample
    stays the periodic strip that the shear-wave test runs on, with a lateral strain
    e = ε_yy of the period (u(x, y + W) = u(x, y) + (0, e W)) found from σ̄_yy = 0.
    Cutting the wrap bonds instead turns the voids that straddle or graze the seam into
    edge notches and thin edge ligaments, which soften the free strip (a sample-size
    effect of order d / W that the periodic strip does not have).

    With K the periodic stiffness (``statics.stiffness_matrix``, wrap bonds included,
    d dofs a particle: u and, under the rotational law, θ) and the elements across the
    seam seeing their far corners as images displaced by ∓(0, e W), the energy is
    Π = ½ uᵀKu − e gᵀu + ½ k_ee e², g and k_ee assembled from those elements' stiffness
    (:func:`seam_coupling`: the triangles' FE stiffness under the seed law, the wrap
    bonds' Hessians under the rotational law). Solved:
    ∂Π/∂u_free = 0 and ∂Π/∂e = 0 (zero net lateral force), one sparse LU factorisation
    for all strains. Returns per strain ``u`` (n, 2), ``theta`` (n,) or None,
    ``stress_pa`` (reaction / (W t), W the period), ``lateral_strain`` (e) and
    ``reaction_n``.
    """
    net = build_network(sample, cfg)
    K = stiffness_matrix(net).tocsr()
    d = dofs(net)
    g, k_ee = seam_coupling(sample, cfg, net)
    col = sample.lattice_col
    left, right = np.flatnonzero(col == col.min()), np.flatnonzero(col == col.max())
    x = sample.position_m[:, 0]
    length = x[right].mean() - x[left].mean()
    fixed = np.concatenate([d * left, d * right, [d * left[0] + 1]])  # + one y: no sliding
    free = np.setdiff1d(np.arange(d * net.n), fixed)
    # bordered system [[K_ff, −g_f], [−g_fᵀ, k_ee]] [u_f; e] = [−K_fp u_p; g_pᵀ u_p]
    gf = sp.csc_matrix(-g[free][:, None])
    a = sp.bmat([[K[free][:, free], gf], [gf.T, sp.csc_matrix([[k_ee]])]]).tocsc()
    # symmetric positive definite: a symmetric ordering (half the fill of COLAMD) and
    # diagonal pivots (the θ rows, N m/rad, are 1e13 smaller than the u rows: partial
    # pivoting then chose off-diagonal pivots and took 40x longer for the same answer)
    lu = spla.splu(
        a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
    )
    k_fp = K[free][:, fixed]
    out = []
    for strain in strains:
        u_fixed = np.zeros(len(fixed))
        u_fixed[len(left) : len(left) + len(right)] = strain * length
        sol = lu.solve(np.concatenate([-(k_fp @ u_fixed), [g[fixed] @ u_fixed]]))
        u = np.zeros(d * net.n)
        u[fixed], u[free] = u_fixed, sol[:-1]
        e = float(sol[-1])
        f = -(K @ u) + g * e  # force of the network on each dof
        reaction = -float(f[d * right].sum())
        out.append(
            {
                "u": u.reshape(-1, d)[:, :2],
                "theta": u.reshape(-1, d)[:, 2] if d == 3 else None,
                "stress_pa": reaction / (sample.width_m * sample.thickness_m),
                "lateral_strain": e,
                "reaction_n": reaction,
            }
        )
    return out


def seam_coupling(sample: Sample, cfg: Config, net: Network) -> tuple[np.ndarray, float]:
    """(g, k_ee) of the elements across the periodic seam for a lateral strain e of the
    period: the sums over them of −H J and Jᵀ H J, H the element's stiffness over its
    dofs and J the displacement its far corners' images get per unit e ((0, ±W) on their
    y dofs). Seed law: the FE triangles with corners in the first and last rows (the top
    corners as images at y − W). Rotational law: the bonds that wrap (the far end's image
    at y ± W), H the bond's Hessian at the reference state (statics.bond_hessians)."""
    g = np.zeros(dofs(net) * net.n)
    k_ee = 0.0
    if net.rotational:
        nbr, w, y = net.neighbour, sample.width_m, net.reference_m[:, 1]
        for k in range(3):  # each bond once, at the end whose slot k < 3 holds it
            i = np.flatnonzero(nbr[:, k] >= 0)
            j = nbr[i, k].astype(np.int64)
            dy = y[j] - y[i]
            wraps = np.abs(dy) > w / 2
            i, j, dy = i[wraps], j[wraps], dy[wraps]
            h = bond_hessians(net, i, np.full(len(i), k))  # over (u_i, θ_i, u_j, θ_j)
            jump = np.zeros((len(i), 6))
            jump[:, 4] = np.where(dy < 0, w, -w)  # j's image above i (dy < 0) or below
            hj = np.einsum("mab,mb->ma", h, jump)
            idx = np.column_stack([3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2])
            np.subtract.at(g, idx.ravel(), hj.ravel())
            k_ee += float(np.einsum("ma,ma->", jump, hj))
        return g, k_ee
    corners, _, _ = triangles(net)
    row = sample.lattice_row[corners]
    across = np.any(row == 0, axis=1) & np.any(row == sample.n_rows - 1, axis=1)
    lam, mu = lame(cfg.material.youngs_modulus_pa, cfg.material.shear_modulus_pa, cfg.model.plane)
    for tri in corners[across]:
        top = sample.lattice_row[tri] == sample.n_rows - 1
        xy = sample.position_m[tri].copy()
        xy[top, 1] -= sample.width_m
        ke = cst_stiffness(xy, lam, mu, sample.thickness_m)
        jump = np.zeros(6)
        jump[2 * np.flatnonzero(top) + 1] = -sample.width_m
        kj = ke @ jump
        g[(2 * tri[:, None] + np.arange(2)).ravel()] -= kj
        k_ee += float(jump @ kj)
    return g, k_ee

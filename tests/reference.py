"""Slow, obvious NumPy twins of the kernels (the tests hold the fast ones to these)."""

from __future__ import annotations

import math

import numpy as np

from lsmshock.springs import TRI_LEFT, TRI_RIGHT, cst_stiffness, lame


def fe_global_stiffness(sample, cfg) -> np.ndarray:
    """Dense global CST stiffness (2n, 2n) over every triangle whose three bonds exist."""
    n = sample.n_particles
    bonded = {(int(a), int(b)) for a, b in sample.bonds}
    nb: dict[int, set[int]] = {i: set() for i in range(n)}
    for a, b in bonded:
        nb[a].add(b)
        nb[b].add(a)
    lam, mu = lame(cfg.material.youngs_modulus_pa, cfg.material.shear_modulus_pa, cfg.model.plane)
    K = np.zeros((2 * n, 2 * n))
    x0, H = sample.position_m, sample.width_m
    seen = set()
    for a in range(n):
        for b in nb[a]:
            for c in nb[a] & nb[b]:
                tri = tuple(sorted((a, b, c)))
                if tri in seen:
                    continue
                seen.add(tri)
                xy = x0[list(tri)].copy()
                xy[:, 1] -= H * np.round((xy[:, 1] - xy[0, 1]) / H)  # unwrap across y
                ke = cst_stiffness(xy, lam, mu, sample.thickness_m)
                dofs = np.ravel([[2 * p, 2 * p + 1] for p in tri])
                K[np.ix_(dofs, dofs)] += ke
    return K


def bond_forces_ref(u, nbr, tri, intact, thr, blocks, knks, dirs):
    """Per-slot loop: forces, and the intact bits after the fracture check."""
    n = len(u)
    f = np.zeros((n, 2))
    out = intact.copy()
    for i in range(n):
        for k in range(6):
            if not (intact[i] >> k) & 1:
                continue
            j = nbr[i, k]
            d = u[j] - u[i]
            nn = dirs[k]
            ss = np.array([-nn[1], nn[0]])
            dn, ds = d @ nn, d @ ss
            kn, ks = knks[k, tri[i, k]]
            energy = 0.5 * kn * max(dn, 0.0) ** 2 + 0.5 * ks * ds**2
            t = thr[0, 0] if thr.shape == (1, 1) else thr[i, k]
            if energy >= t:
                out[i] &= ~np.uint8(1 << k)
            else:
                f[i] += blocks[k, tri[i, k]] @ d
    return f, out


def contact_ref(xy, v, pairs_of, nbr, intact, kn, mu, c_cap, spacing, width):
    """Contact force on each listed particle from every unbonded partner closer than l."""
    f = {}
    for i, partners in pairs_of.items():
        fi = np.zeros(2)
        for j in partners:
            r = xy[j] - xy[i]
            r[1] -= width * math.floor(r[1] / width + 0.5)
            dist = np.hypot(*r)
            neighbour = any(nbr[i, k] == j for k in range(6))  # slot_contacts' business
            if dist >= spacing or neighbour:
                continue
            nhat = r / dist
            fn = kn * (spacing - dist)
            fi -= fn * nhat
            w = v[j] - v[i]
            t = w - (w @ nhat) * nhat
            vt = np.hypot(*t)
            if vt > 0:
                fi += min(mu * fn, c_cap * vt) * t / vt
        f[i] = fi
    return f


def slot_contacts_ref(u, v, nbr, intact0, intact, dirs, kn, mu, c_cap, spacing):
    """Contact force on each particle from the partners of its broken bonds."""
    n = len(u)
    f = np.zeros((n, 2))
    for i in range(n):
        for k in range(6):
            if not ((intact0[i] >> k) & 1) or (intact[i] >> k) & 1:
                continue
            j = nbr[i, k]
            r = spacing * dirs[k] + u[j] - u[i]
            dist = np.hypot(*r)
            if dist >= spacing:
                continue
            nhat = r / dist
            fn = kn * (spacing - dist)
            f[i] -= fn * nhat
            w = v[j] - v[i]
            t = w - (w @ nhat) * nhat
            vt = np.hypot(*t)
            if vt > 0:
                f[i] += min(mu * fn, c_cap * vt) * t / vt
    return f


def slot_spring_ref(u, v, nbr, intact0, intact, dirs, kn, mu, spacing, stick, kt, dt):
    """The spring-slider law of the slot contacts (kernels/contact.py): force on each
    particle from the partners of its broken bonds, the advanced stretches, and the
    friction power per particle (half per pair)."""
    n = len(u)
    f = np.zeros((n, 2))
    new = np.zeros_like(stick)
    power = np.zeros(n)
    for i in range(n):
        for k in range(6):
            if not ((intact0[i] >> k) & 1) or (intact[i] >> k) & 1:
                continue
            j = nbr[i, k]
            r = spacing * dirs[k] + u[j] - u[i]
            dist = np.hypot(*r)
            nhat = r / dist
            that = np.array([-nhat[1], nhat[0]])
            fn = kn * max(spacing - dist, 0.0)
            ds = (v[j] - v[i]) @ that * dt
            s = np.clip(stick[i, k] + ds, -mu * fn / kt, mu * fn / kt)
            if dist >= spacing:  # apart: the stretch is let go, s = 0, no force
                s, fn = 0.0, 0.0
            new[i, k] = s
            f[i] += -fn * nhat + kt * s * that
            s0 = stick[i, k]
            power[i] += 0.5 * (0.5 * kt * (s0 + s) * ds - 0.5 * kt * (s * s - s0 * s0)) / dt
    return f, new, power


def pair_contacts_ref(xy, v, nbr, kn, mu, c_cap, spacing, width, v_work=None):
    """Contact of every pair closer than l that are not lattice neighbours (brute force
    over all pairs): (force (n, 2), friction power (W), contact energy (J)). The power
    is the friction force's (taken at ``v``) times the relative velocity at ``v_work``
    (default ``v``: f_t |v_t|)."""
    n = len(xy)
    d = xy[None, :, :] - xy[:, None, :]
    d[..., 1] -= width * np.floor(d[..., 1] / width + 0.5)
    close = np.hypot(d[..., 0], d[..., 1]) < spacing
    np.fill_diagonal(close, False)
    pairs_of = {i: [int(j) for j in np.flatnonzero(close[i])] for i in range(n)}
    f = contact_ref(xy, v, pairs_of, nbr, np.zeros(n, np.uint8), kn, mu, c_cap, spacing, width)
    force = np.array([f[i] for i in range(n)])
    power = energy = 0.0
    for i, js in pairs_of.items():
        for j in js:
            if j < i or any(nbr[i, k] == j for k in range(6)):
                continue
            r = xy[j] - xy[i]
            r[1] -= width * math.floor(r[1] / width + 0.5)
            dist = np.hypot(*r)
            nhat = r / dist
            fn = kn * (spacing - dist)
            w = v[j] - v[i]
            t = w - (w @ nhat) * nhat
            vt = np.hypot(*t)
            if vt > 0:
                w_work = w if v_work is None else v_work[j] - v_work[i]
                power += min(mu * fn, c_cap * vt) * (t / vt) @ w_work
            energy += 0.5 * kn * (spacing - dist) ** 2
    return force, power, energy


def slot_power_ref(u, v, nbr, intact0, intact, dirs, kn, mu, c_cap, spacing, v_work=None):
    """Friction power (W) of the capped law over the contacts of broken bonds: the
    friction force (taken at ``v``) times the relative velocity at ``v_work`` (default
    ``v``)."""
    total = 0.0
    for i in range(len(u)):
        for k in range(6):
            if not ((intact0[i] >> k) & 1) or (intact[i] >> k) & 1:
                continue
            j = nbr[i, k]
            r = spacing * dirs[k] + u[j] - u[i]
            dist = np.hypot(*r)
            if dist >= spacing:
                continue
            nhat = r / dist
            w = v[j] - v[i]
            t = w - (w @ nhat) * nhat
            vt = np.hypot(*t)
            if vt > 0:
                w_work = w if v_work is None else v_work[j] - v_work[i]
                ft = min(mu * kn * (spacing - dist), c_cap * vt)
                total += 0.5 * ft * (t / vt) @ w_work  # half per end
    return total


def run_steps_ref(nsteps, dt, net, law, u, v, f, intact, drive):
    """Velocity Verlet as kernels/integrate.py orders one step, in plain NumPy: half
    kick (driven particles held at their velocity; a pressure plate kicks its own),
    drift, forces (bonds with the fracture check, contacts of broken bonds, contact of
    every other pair closer than l, dashpot), half kick, and the ledger, whose friction
    and dashpot dissipation are the forces of the step times the full-step velocity
    after the closing half kick (docs/model.md §8b). No fused kicks, no flush to zero,
    no pair list.

    ``drive``: dict of driven (d,), velocity (2,), push (N), inv_mass (1/kg), dashpot
    (a,), dashpot_c (2,). Returns (u, v, f, intact, ledger), the ledger a dict of
    work_j, impulse_x_n_s, dashpot_j, friction_j, dashpot_impulse_x_n_s.
    """
    u, v, f, intact = u.copy(), v.copy(), f.copy(), intact.copy()
    driven, vd = drive["driven"], np.array(drive["velocity"], float)
    free = np.ones(len(u), bool)
    free[driven] = False
    h, h_plate = 0.5 * dt / net.mass_kg, 0.5 * dt * drive["inv_mass"]
    ledger = {"work_j": 0.0, "impulse_x_n_s": 0.0, "dashpot_j": 0.0, "friction_j": 0.0}
    ledger["dashpot_impulse_x_n_s"] = 0.0
    f_drive = f[driven].sum(axis=0)
    f_dash = np.zeros(2)  # the dashpot's force of the step before (none at the start)
    kn, mu, cap, l, w = law.kn, law.mu, law.c_cap, net.spacing_m, net.width_m
    for _ in range(nsteps):
        vd[0] += h_plate * (drive["push"] + f_drive[0])
        v[free] += h * f[free]
        v[driven] = vd
        u += dt * v
        f, intact = bond_forces_ref(
            u, net.neighbour, net.tri_mask, intact, net.threshold_j, net.blocks, net.knks,
            net.directions,
        )  # fmt: skip
        args = (u, v, net.neighbour, net.intact0, intact, net.directions, kn, mu, cap, l)
        f += slot_contacts_ref(*args)
        pair_f, pair_power, _ = pair_contacts_ref(
            net.reference_m + u, v, net.neighbour, kn, mu, cap, l, w
        )
        f += pair_f
        d, c = drive["dashpot"], drive["dashpot_c"]
        f[d] -= c * v[d]
        new = f[driven].sum(axis=0)
        v_full = v.copy()  # the closing half kick's velocity, which the work is done at
        v_full[free] += h * f[free]
        v_full[driven, 0] += h_plate * (drive["push"] + new[0])  # a pressure plate's
        _, pair_work, _ = pair_contacts_ref(
            net.reference_m + u, v, net.neighbour, kn, mu, cap, l, w, v_work=v_full
        )
        ledger["friction_j"] += (slot_power_ref(*args, v_work=v_full) + pair_work) * dt
        ledger["dashpot_j"] += float(np.sum(c * v[d] * v_full[d])) * dt
        f_dash_new = -(c * v[d]).sum(axis=0)
        ledger["dashpot_impulse_x_n_s"] += 0.5 * (f_dash[0] + f_dash_new[0]) * dt
        f_dash = f_dash_new
        mean = 0.5 * (f_drive + new)
        ledger["work_j"] -= float(mean @ vd) * dt
        ledger["impulse_x_n_s"] -= mean[0] * dt
        f_drive = new
        vd[0] += h_plate * (drive["push"] + f_drive[0])
        v[free] += h * f[free]
        v[driven] = vd
    return u, v, f, intact, ledger


def rotational_ref(x0, u, theta, bonds, kn, ks, kb, spacing, width, thr=None, ks_break=None):
    """The rotational law bond by bond (docs/model.md §3b), a plain loop over the bond list
    ``bonds`` (b, 2) i < j: chord angle from the absolute atan2 of the current vector
    (folded periodically in y) minus the reference angle, then wrapped. Returns
    (forces (n, 2), moments (n,), energy, broken (b,) bool, released energy): with
    ``thr`` (b,) thresholds U_s, bonds with ½ kn ⟨δn⟩₊² + ½ ks_break δs² ≥ U_s break first
    and carry nothing (``ks_break`` = w ks, default ks); ``released`` is the U they held
    but its compressive normal part (which the contact of the broken pair takes over)."""
    n = len(u)
    f = np.zeros((n, 2))
    m = np.zeros(n)
    energy = released = 0.0
    broken = np.zeros(len(bonds), bool)
    ks_break = ks if ks_break is None else ks_break
    for b, (i, j) in enumerate(bonds):
        r0 = x0[j] - x0[i]
        r0[1] -= width * round(r0[1] / width)
        r = r0 + u[j] - u[i]
        phi0 = math.atan2(r0[1], r0[0])
        dist = math.hypot(r[0], r[1])
        alpha = math.atan2(r[1], r[0]) - phi0
        gamma = math.remainder(alpha - 0.5 * (theta[i] + theta[j]), 2 * math.pi)
        dn, ds, dth = dist - spacing, spacing * gamma, theta[j] - theta[i]
        u_bond = 0.5 * (kn * dn * dn + ks * ds * ds + kb * dth * dth)
        if thr is not None and 0.5 * (kn * max(dn, 0.0) ** 2 + ks_break * ds * ds) >= thr[b]:
            broken[b] = True
            released += u_bond - 0.5 * kn * min(dn, 0.0) ** 2  # compression: to the contact
            continue
        energy += u_bond
        nv = r / dist
        sv = np.array([-nv[1], nv[0]])
        f_j = -kn * dn * nv - ks * spacing * ds / dist * sv
        f[j] += f_j
        f[i] -= f_j
        m[i] += 0.5 * ks * spacing * ds + kb * dth
        m[j] += 0.5 * ks * spacing * ds - kb * dth
    return f, m, energy, broken, released


# the seed law's element stress (lsmshock/element_stress.py, kernels/element.py)
#: per triangle kind: (first corner's slot to the second corner, base slots of corners)
_KINDS = {"up": (0, 1, (0, 2, 4)), "down": (5, 0, (5, 1, 3))}


def _corners(net, kind: str) -> tuple[np.ndarray, np.ndarray]:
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


def _kirchhoff(h: np.ndarray, lam: float, mu: float) -> np.ndarray:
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


def element_correction_ref(net, u: np.ndarray, intact: np.ndarray, lam_mu) -> np.ndarray:
    """(n, 3) to add to the bond virial Σ_j r_ij ⊗ f_ij (N m, xx, yy, xy) of the seed law
    so that, over 2 A t, it gives the element stress of every intact triangle: per
    corner, + 2 t (A_T / 3) τ_T, − the triangle's share of its two bonds' virial
    (sym(r ⊗ S_T (u_j − u_c)), r the current bond vector, as kernels/bonds.bond_virial).
    ``lam_mu`` the Lamé constants (Pa) of the elements. The NumPy twin of
    kernels/element.py: triangle by kind and corner, scattered with np.add.at."""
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
        sig = _kirchhoff(_gradient(x, u[tri]), lam, mu)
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

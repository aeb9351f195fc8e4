"""Slow, obvious NumPy twins of the kernels (the tests hold the fast ones to these)."""

from __future__ import annotations

import math

import numpy as np

from lsmshock.springs import cst_stiffness, lame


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


def pair_contacts_ref(xy, v, nbr, kn, mu, c_cap, spacing, width):
    """Contact of every pair closer than l that are not lattice neighbours (brute force
    over all pairs): (force (n, 2), friction power (W), contact energy (J))."""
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
                power += min(mu * fn, c_cap * vt) * vt
            energy += 0.5 * kn * (spacing - dist) ** 2
    return force, power, energy


def slot_power_ref(u, v, nbr, intact0, intact, dirs, kn, mu, c_cap, spacing):
    """Friction power (W) of the capped law over the contacts of broken bonds."""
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
                total += 0.5 * min(mu * kn * (spacing - dist), c_cap * vt) * vt  # half per end
    return total


def run_steps_ref(nsteps, dt, net, law, u, v, f, intact, drive):
    """Velocity Verlet as kernels/integrate.py orders one step, in plain NumPy: half
    kick (driven particles held at their velocity; a pressure plate kicks its own),
    drift, forces (bonds with the fracture check, contacts of broken bonds, contact of
    every other pair closer than l, dashpot), half kick, and the ledger. No fused kicks,
    no flush to zero, no pair list.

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
        ledger["friction_j"] += (slot_power_ref(*args) + pair_power) * dt
        d, c = drive["dashpot"], drive["dashpot_c"]
        f[d] -= c * v[d]
        ledger["dashpot_j"] += float(np.sum(c * v[d] ** 2)) * dt
        f_dash_new = -(c * v[d]).sum(axis=0)
        ledger["dashpot_impulse_x_n_s"] += 0.5 * (f_dash[0] + f_dash_new[0]) * dt
        f_dash = f_dash_new
        new = f[driven].sum(axis=0)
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

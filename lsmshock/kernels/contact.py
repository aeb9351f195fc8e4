"""Contact between unbonded particles: repulsion and capped Coulomb friction (docs/model.md §5).

For two particles closer than l that share no intact bond, with r̂ from i to j:

    f_i = −kn (l − r) r̂ + min(μ kn (l − r), c_cap |v_t|) v̂_t,   v_t the tangential part
    of v_j − v_i,  c_cap = m / (12 T),  Δt ≤ T,

so friction drags i along with j and never exceeds μ f_n. Under the rotational law
(particles that turn, kernels/rotational.py) w is the relative velocity of the contact
points at ± r/2, w = v_j − v_i + ½ (ω_i + ω_j) (r_y, −r_x), and the friction's torque
½ r × f_i turns both particles alike (M_i = M_j = ½ r × f_i: with the orbital r × f_j
the pair's angular momentum is conserved); a pair turning rigidly has w = 0. Here
v_t is the tangential part of w.

The cap keeps the explicit scheme stable at low slip speed: a pair's friction cannot
reverse its slip within one step even with six contacts (c_cap Δt / m ≤ 1/12), where a
plain regularised Coulomb law of small slip velocity is a stiff damper that blows up
(c Δt / m > 2). T is a fixed fraction of the network's stability bound
(contact.friction_cap_time), not the step: a cap tied to Δt made the law itself change
with Δt, and with it the damage of a shattering void (README "Speed against accuracy").
Only particles that miss a bond can touch a non-neighbour, so the candidate list holds
just those; their pair list is kernels/pairs.py's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from lsmshock.kernels import njit

#: particles per block of slot_contacts' power sum (fixed, so the sum does not depend on
#: the thread count; a block is also the unit the threads share, so a sample of fewer
#: than 2 x SUM_BLOCK particles runs that kernel on one thread)
SUM_BLOCK = 4096


@njit(inline=True)
def pair_force(rx, ry, wx, wy, kn, mu, c_cap, spacing):
    """The contact law for one pair closer than l: force on i (px, py) for r = x_j − x_i
    and w = v_j − v_i, its friction part (qx, qy) (N), the friction power F_fr · w (W)
    and the contact energy (J) of the pair."""
    r = math.sqrt(rx * rx + ry * ry)
    nx = rx / r
    ny = ry / r
    fn = kn * (spacing - r)
    px = -fn * nx
    py = -fn * ny
    qx = 0.0
    qy = 0.0
    power = 0.0
    if mu > 0.0:
        wn = wx * nx + wy * ny
        tx = wx - wn * nx
        ty = wy - wn * ny
        vt = math.sqrt(tx * tx + ty * ty)
        if vt > 0.0:
            ft = min(mu * fn, c_cap * vt) / vt
            qx = ft * tx
            qy = ft * ty
            px += qx
            py += qy
            power = ft * vt * vt
    return px, py, qx, qy, power, 0.5 * kn * (spacing - r) ** 2


@njit(inline=True)
def relative_velocity(v, omega, i, j, rx, ry):
    """w = v_j − v_i, plus ½ (ω_i + ω_j) (r_y, −r_x) under the rotational law (``omega``
    of size n; size 0: no spin): the relative velocity of the contact points at ± r/2."""
    wx = v[j, 0] - v[i, 0]
    wy = v[j, 1] - v[i, 1]
    if omega.shape[0] > 0:
        ws = 0.5 * (omega[i] + omega[j])
        wx += ws * ry
        wy -= ws * rx
    return wx, wy


@njit(parallel=True)
def contact_forces(p, b, law, pairs, want_virial):
    """Add contact forces to ``p.f`` for the candidates of ``pairs`` (their lists hold no
    lattice neighbours: those are ``slot_contacts``'); per candidate write the friction
    power dissipated (W, half of each pair) into ``pairs.power`` and the contact energy
    (J, half of ½ kn (l − r)² per pair) into ``pairs.energy``; with ``want_virial`` also
    Σ_j r_ij ⊗ f_ij as (xx, yy, xy) into ``pairs.virial`` (c, 3); where ``p.friction``
    is kept, add the friction's force and moment on each candidate to it."""
    x0 = b.x0
    u = p.u
    v = p.v
    f = p.f
    cand = pairs.cand
    offsets = pairs.offsets
    partners = pairs.partners
    power = pairs.power
    energy = pairs.energy
    virial = pairs.virial
    kn = law.kn
    mu = law.mu
    c_cap = law.c_cap
    spacing = b.spacing
    width = b.width
    omega = p.omega
    moment = p.moment
    spin = omega.shape[0] > 0
    friction = p.friction
    keep = friction.shape[0] > 0
    for a in prange(cand.shape[0]):
        i = cand[a]
        xi = x0[i, 0] + u[i, 0]
        yi = x0[i, 1] + u[i, 1]
        fx = 0.0
        fy = 0.0
        sx = 0.0
        sy = 0.0
        mz = 0.0
        pw = 0.0
        en = 0.0
        wxx = 0.0
        wyy = 0.0
        wxy = 0.0
        for q in range(offsets[a], offsets[a + 1]):
            j = partners[q]
            rx = x0[j, 0] + u[j, 0] - xi
            ry = x0[j, 1] + u[j, 1] - yi
            ry -= width * math.floor(ry / width + 0.5)
            r2 = rx * rx + ry * ry
            if r2 >= spacing * spacing or r2 == 0.0:
                continue
            wx, wy = relative_velocity(v, omega, i, j, rx, ry)
            px, py, qx, qy, pp, pe = pair_force(rx, ry, wx, wy, kn, mu, c_cap, spacing)
            pw += 0.5 * pp  # each pair is seen from both ends
            en += 0.5 * pe
            fx += px
            fy += py
            sx += qx
            sy += qy
            if spin:
                mz += 0.5 * (rx * py - ry * px)
            if want_virial:
                wxx += rx * px
                wyy += ry * py
                wxy += 0.5 * (rx * py + ry * px)
        f[i, 0] += fx
        f[i, 1] += fy
        if spin:
            moment[i] += mz
        if keep and pw > 0.0:  # no power, no friction: nothing to add
            friction[i, 0] += sx
            friction[i, 1] += sy
            friction[i, 2] += mz
        power[a] = pw
        energy[a] = en
        if want_virial:
            virial[a, 0] = wxx
            virial[a, 1] = wyy
            virial[a, 2] = wxy


@njit()
def slot_contacts(p, b, law, slots, virial, want_virial, dt, advance):
    """Contact between the two ends of every broken bond, from the slot table.

    A broken bond's partners touch from the step it breaks, before any pair-list
    rebuild: a stale list would let them overlap unseen and then push them apart with
    a large kn (l − r) at the next rebuild, creating energy. The bond vector is the
    lattice one, l n_k + u_j − u_i (no periodic image needed). Adds to ``p.f``; writes
    the friction power (W, half per pair) and contact energy (J, half per pair) of each
    particle with a broken bond into ``slots.power`` and ``slots.energy`` (and with
    ``want_virial`` Σ_j r_ij ⊗ f_ij as (xx, yy, xy) into ``virial`` (n, 3)); returns the
    total power, summed per block of ``SUM_BLOCK`` particles in index order and then over
    the blocks, so that it is the same for any thread count (a prange reduction's order
    follows the threads) without a serial pass over all particles.

    Friction: with ``law.kt`` = 0 the capped law of ``pair_force``. With ``kt`` > 0 a
    spring-slider with memory (contact.friction_law = "spring"): ``slots.stick[i, k]`` (m) is
    the tangential spring's stretch s, t̂ = r̂ turned +90°,

        s ← s + (w · t̂) Δt  (``advance``; else s as stored),  s ← clip(s, ± μ f_n / kt),
        f_i = −f_n r̂ + kt s t̂,   energy ½ kt s² (half per end),

    so a closed crack holds shear up to μ f_n statically, and slips at μ f_n beyond.
    Dissipation of a step: the work into the spring, ½ kt (s₀ + s) Δs_t (velocity
    Verlet's mean force times the tangential displacement Δs_t = (w · t̂) Δt), less the
    change ½ kt (s² − s₀²) of what it stores: zero while it sticks; on the step the ends
    part, the same with s = 0. This is the integrator's own work, so the energy balance
    closes; it is ≥ 0 but where f_n falls and the shear reverses past the opposite
    limit within one step (a second-order remainder). s = 0 while the ends are apart.
    s is a scalar along t̂, which turns with the pair: without particle spin a pair
    turning as a rigid body also stretches it (as the linear bonds resist rotation);
    under the rotational law w carries the spin terms and a rigid turn does not.
    Both ends see r, w and t̂ negated, so they keep bitwise-equal s and exert opposite
    forces. A new contact starts with s = 0: the bond's shear load is not handed over.

    Two passes, one arithmetic: the capped law without the virial (every step of a run
    under the default friction law) goes through ``_capped_slot_pass``, whose per-slot
    loop stores nothing (no virial, no ``stick``): 1.07x faster on the shattered 9.3 %
    scene (scripts/studies/slot_select_probe.py), the same bits
    (tests/unit/test_kernels.py); everything else goes through ``_slot_pass``.
    """
    if law.kt == 0.0 and not want_virial:
        return _capped_slot_pass(p, b, law, slots)
    return _slot_pass(p, b, law, slots, virial, want_virial, dt, advance)


@njit(parallel=True)
def _capped_slot_pass(p, b, law, slots):
    """``slot_contacts`` under the capped law (``law.kt`` = 0), without the virial."""
    u = p.u
    v = p.v
    f = p.f
    intact = p.intact
    nbr = b.nbr
    intact0 = b.intact0
    dirs = b.dirs
    spacing = b.spacing
    kn = law.kn
    mu = law.mu
    c_cap = law.c_cap
    power = slots.power
    energy = slots.energy
    omega = p.omega
    moment = p.moment
    spin = omega.shape[0] > 0
    friction = p.friction
    keep = friction.shape[0] > 0
    n = u.shape[0]
    blocks = (n + SUM_BLOCK - 1) // SUM_BLOCK
    partial = np.empty(blocks)
    for blk in prange(blocks):
        block_power = 0.0
        for i in range(blk * SUM_BLOCK, min(n, (blk + 1) * SUM_BLOCK)):
            lost = np.int64(intact0[i]) & ~np.int64(intact[i])
            if lost == 0:
                continue
            fx, fy, sx, sy, mz, pw, en = _capped_slot_particle(
                i, lost, u, v, omega, nbr, dirs, kn, mu, c_cap, spacing
            )
            f[i, 0] += fx
            f[i, 1] += fy
            if spin:
                moment[i] += mz
            if keep and pw > 0.0:
                friction[i, 0] += sx
                friction[i, 1] += sy
                friction[i, 2] += mz
            power[i] = pw
            energy[i] = en
            block_power += pw
        partial[blk] = block_power
    total = 0.0
    for blk in range(blocks):  # the blocks are fixed by n: the same sum for any threads
        total += partial[blk]
    return total


@njit(inline=True)
def _capped_slot_particle(i, lost, u, v, omega, nbr, dirs, kn, mu, c_cap, spacing):
    """``_slot_particle`` under the capped law without the virial: the same operations
    in the same order, so the same bits; also the friction's part (sx, sy) of the force."""
    fx = 0.0
    fy = 0.0
    sx = 0.0
    sy = 0.0
    mz = 0.0
    pw = 0.0
    en = 0.0
    spin = omega.shape[0] > 0
    for k in range(6):
        if (lost >> k) & 1:
            j = nbr[i, k]
            dx = u[j, 0] - u[i, 0]
            dy = u[j, 1] - u[i, 1]
            rx = spacing * dirs[k, 0] + dx
            ry = spacing * dirs[k, 1] + dy
            r2 = rx * rx + ry * ry
            if r2 < spacing * spacing and r2 > 0.0:
                wx, wy = relative_velocity(v, omega, i, j, rx, ry)
                px, py, qx, qy, pp, pe = pair_force(rx, ry, wx, wy, kn, mu, c_cap, spacing)
                pw += 0.5 * pp  # each pair is seen from both ends
                en += 0.5 * pe
                fx += px
                fy += py
                sx += qx
                sy += qy
                if spin:
                    mz += 0.5 * (rx * py - ry * px)
    return fx, fy, sx, sy, mz, pw, en


@njit(parallel=True)
def _slot_pass(p, b, law, slots, virial, want_virial, dt, advance):
    """``slot_contacts`` in general: either friction law, with or without the virial."""
    u = p.u
    v = p.v
    f = p.f
    intact = p.intact
    nbr = b.nbr
    intact0 = b.intact0
    dirs = b.dirs
    spacing = b.spacing
    kn = law.kn
    mu = law.mu
    c_cap = law.c_cap
    kt = law.kt
    power = slots.power
    energy = slots.energy
    stick = slots.stick
    omega = p.omega
    moment = p.moment
    spin = omega.shape[0] > 0
    friction = p.friction
    keep = friction.shape[0] > 0 and kt == 0.0  # the spring-slider books its own work
    n = u.shape[0]
    blocks = (n + SUM_BLOCK - 1) // SUM_BLOCK
    partial = np.empty(blocks)
    for blk in prange(blocks):
        block_power = 0.0
        for i in range(blk * SUM_BLOCK, min(n, (blk + 1) * SUM_BLOCK)):
            lost = np.int64(intact0[i]) & ~np.int64(intact[i])
            if lost == 0:
                continue
            fx, fy, sx, sy, mz, pw, en = _slot_particle(
                i, lost, u, v, omega, nbr, dirs, kn, mu, c_cap, spacing, virial,
                want_virial, stick, kt, dt, advance,
            )  # fmt: skip
            f[i, 0] += fx
            f[i, 1] += fy
            if spin:
                moment[i] += mz
            if keep and pw > 0.0:
                friction[i, 0] += sx
                friction[i, 1] += sy
                friction[i, 2] += mz
            power[i] = pw
            energy[i] = en
            block_power += pw
        partial[blk] = block_power
    total = 0.0
    for blk in range(blocks):  # the blocks are fixed by n: the same sum for any threads
        total += partial[blk]
    return total


@njit(inline=True)
def _slot_particle(
    i, lost, u, v, omega, nbr, dirs, kn, mu, c_cap, spacing, virial, want_virial, stick, kt,
    dt, advance,
):  # fmt: skip
    """Force (fx, fy), the capped friction's part of it (sx, sy; 0 under the
    spring-slider), moment (the friction's, 0 without spin), friction power and contact
    energy of particle i's broken slots ``lost`` (``slot_contacts``)."""
    fx = 0.0
    fy = 0.0
    sx = 0.0
    sy = 0.0
    mz = 0.0
    pw = 0.0
    en = 0.0
    spin = omega.shape[0] > 0
    for k in range(6):
        if (lost >> k) & 1:
            j = nbr[i, k]
            dx = u[j, 0] - u[i, 0]
            dy = u[j, 1] - u[i, 1]
            rx = spacing * dirs[k, 0] + dx
            ry = spacing * dirs[k, 1] + dy
            r2 = rx * rx + ry * ry
            if r2 < spacing * spacing and r2 > 0.0:
                wx, wy = relative_velocity(v, omega, i, j, rx, ry)
                if kt > 0.0:
                    px, py, pp, pe = _spring_slider(
                        rx, ry, wx, wy, kn, mu, spacing, stick, i, k, kt, dt, advance
                    )
                else:
                    px, py, qx, qy, pp, pe = pair_force(rx, ry, wx, wy, kn, mu, c_cap, spacing)
                    sx += qx
                    sy += qy
                pw += 0.5 * pp  # each pair is seen from both ends
                en += 0.5 * pe
                fx += px
                fy += py
                if spin:
                    mz += 0.5 * (rx * py - ry * px)
                if want_virial:
                    virial[i, 0] += rx * px
                    virial[i, 1] += ry * py
                    virial[i, 2] += 0.5 * (rx * py + ry * px)
            elif advance and stick[i, k] != 0.0:
                # the ends part: the spring lets go of what it held and of the step's work
                s0 = stick[i, k]
                wx, wy = relative_velocity(v, omega, i, j, rx, ry)
                r = math.sqrt(r2)
                step = (wy * rx - wx * ry) / r * dt
                pw += 0.5 * (0.5 * kt * s0 * step + 0.5 * kt * s0 * s0) / dt
                stick[i, k] = 0.0
    return fx, fy, sx, sy, mz, pw, en


@njit(inline=True)
def _spring_slider(rx, ry, wx, wy, kn, mu, spacing, stick, i, k, kt, dt, advance):
    """Force on i (px, py), friction power (W) and contact energy (J) of the slot
    contact (i, k) under the spring-slider law of ``slot_contacts``; updates
    ``stick[i, k]`` when ``advance``."""
    r = math.sqrt(rx * rx + ry * ry)
    nx = rx / r
    ny = ry / r
    tx = -ny
    ty = nx
    fn = kn * (spacing - r)
    s0 = stick[i, k]
    step = (wx * tx + wy * ty) * dt if advance else 0.0
    s = s0 + step
    limit = mu * fn / kt
    if abs(s) > limit:
        s = limit if s > 0.0 else -limit
    power = 0.0
    if advance:
        stick[i, k] = s
        # work into the spring over the step (the integrator's mean force times the
        # step's tangential displacement) less what it stores: zero while it sticks
        power = (0.5 * kt * (s0 + s) * step - 0.5 * kt * (s * s - s0 * s0)) / dt
    ft = kt * s
    px = -fn * nx + ft * tx
    py = -fn * ny + ft * ty
    return px, py, power, 0.5 * kn * (spacing - r) ** 2 + 0.5 * kt * s * s

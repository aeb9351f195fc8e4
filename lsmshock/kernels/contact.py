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
just those; a serial cell list (cells of at least the cutoff) builds the pair list in a
fixed order, so the result does not depend on the thread count.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from lsmshock.kernels import njit


@njit(inline=True)
def pair_force(rx, ry, wx, wy, kn, mu, c_cap, spacing):
    """The contact law for one pair closer than l: force on i (px, py) for r = x_j − x_i
    and w = v_j − v_i, with the friction power (W) and contact energy (J) of the pair."""
    r = math.sqrt(rx * rx + ry * ry)
    nx = rx / r
    ny = ry / r
    fn = kn * (spacing - r)
    px = -fn * nx
    py = -fn * ny
    power = 0.0
    if mu > 0.0:
        wn = wx * nx + wy * ny
        tx = wx - wn * nx
        ty = wy - wn * ny
        vt = math.sqrt(tx * tx + ty * ty)
        if vt > 0.0:
            ft = min(mu * fn, c_cap * vt) / vt
            px += ft * tx
            py += ft * ty
            power = ft * vt * vt
    return px, py, power, 0.5 * kn * (spacing - r) ** 2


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


TABLE_WIDE = 16  # partners per candidate in build_pairs' first search (more: a second)


@njit()
def bin_cells(xy, idx, cell_min, width):
    """Counting sort of the points ``xy[idx]`` (at least one) into cells at least
    ``cell_min`` wide in x and y, periodic in y (period ``width``), numbered row by row
    like the particles, at most ~one cell per point (a spread-out or blown-up set stays
    cheap).

    Returns (x_min, cell_w, nx, ny, cell, start, order): point s (``xy[idx[s]]``) is in
    cell ``cell[s]`` = cy nx + cx, and the points of cell q are ``order[start[q]:start[q +
    1]]`` (positions s in ``idx``).
    """
    c = idx.shape[0]
    xmin = xy[idx[0], 0]
    xmax = xmin
    for a in range(c):
        x = xy[idx[a], 0]
        xmin = min(xmin, x)
        xmax = max(xmax, x)
    nx = max(1, min(int(min((xmax - xmin) / cell_min, 4.0 * c + 16.0)), 4 * c + 16))
    ny = max(1, min(int(width / cell_min), 4 * c + 16))
    cell_w = max((xmax - xmin) / nx, 1e-300)
    cell = np.empty(c, np.int64)
    start = np.zeros(nx * ny + 1, np.int64)
    for a in range(c):
        i = idx[a]
        cx = min(int((xy[i, 0] - xmin) / cell_w), nx - 1)
        cy = int((xy[i, 1] % width) / width * ny) % ny
        cell[a] = cy * nx + cx
        start[cell[a] + 1] += 1
    for q in range(nx * ny):
        start[q + 1] += start[q]
    order = np.empty(c, np.int64)
    fill = start[:-1].copy()
    for a in range(c):
        order[fill[cell[a]]] = a
        fill[cell[a]] += 1
    return xmin, cell_w, nx, ny, cell, start, order


@njit()
def build_pairs(xy, cand, reach, width, ids, nbr):
    """(offsets, partners) of ``build_pairs_cells``: the pair list alone."""
    out = build_pairs_cells(xy, cand, reach, width, ids, nbr)
    return out[0], out[1]


@njit(parallel=True)
def build_pairs_cells(xy, cand, reach, width, ids, nbr):
    """Pair list of candidates closer than the mean of their reaches, |x_j − x_i| <
    (reach[a] + reach[b]) / 2 (a, b their positions in ``cand``; periodic y of period
    ``width``), leaving out lattice neighbours (``nbr[ids[i]]`` holds ``ids[j]``): their
    contact is the slot table's (``slot_contacts``). A reach is l + s, s the candidate's
    skin: a pair left out cannot come into contact while every candidate has drifted
    less than half its own skin (``max_drift_ratio2``), since s_i/2 + s_j/2 is the gap.

    Returns CSR arrays (offsets (c + 1,), partners (p,)) indexed by candidate position:
    partners of ``cand[c]`` are ``partners[offsets[c]:offsets[c + 1]]`` (indices of ``xy``),
    then the cells (x_min, cell_w, nx, ny, start, order) as ``bin_cells`` gives them, at
    least the largest reach wide (the fast candidates' grid reuses them).
    Cells of at least the cutoff, numbered row by row like the particles (memory order);
    a counting sort bins the candidates, and the search runs in parallel into a table
    of ``TABLE_WIDE`` partners per candidate (again, wider, if one has more); the partner
    order depends only on the cells, not on the thread count.
    """
    c = cand.shape[0]
    offsets = np.zeros(c + 1, np.int64)
    if c == 0:
        empty = np.zeros(0, np.int64)
        return offsets, empty, 0.0, 1.0, 1, 1, np.zeros(2, np.int64), empty
    cutoff = 0.0  # cells at least the largest reach wide
    for a in range(c):
        cutoff = max(cutoff, reach[a])
    xmin, cell_w, nx, ny, cell, start, order = bin_cells(xy, cand, cutoff, width)
    # cell-ordered copies of the points: a cell row's three cells are one contiguous run
    xs = np.empty(c)
    ys = np.empty(c)
    rs = np.empty(c)
    js = np.empty(c, np.int64)
    for s in prange(c):
        b = order[s]
        xs[s] = xy[cand[b], 0]
        ys[s] = xy[cand[b], 1]
        rs[s] = reach[b]
        js[s] = cand[b]
    # partners go into a table TABLE_WIDE wide (a few partners are usual: a full-width
    # table, as wide as the fullest 3 x 3 block, cost more to fault in than the search);
    # a candidate with more is counted, and the search runs again as wide as needed
    table = np.empty((c, TABLE_WIDE), np.int32)
    count = _search_all(
        xy, cand, reach, cell, start, nx, ny, xs, ys, rs, js, width, ids, nbr, table
    )
    need = count.max()
    if need > TABLE_WIDE:
        table = np.empty((c, need), np.int32)
        count = _search_all(
            xy, cand, reach, cell, start, nx, ny, xs, ys, rs, js, width, ids, nbr, table
        )
    for a in range(c):
        offsets[a + 1] = offsets[a] + count[a]
    partners = np.empty(offsets[c], np.int64)
    for a in prange(c):
        partners[offsets[a] : offsets[a + 1]] = table[a, : count[a]]
    return offsets, partners, xmin, cell_w, nx, ny, start, order


@njit(parallel=True)
def _search_all(xy, cand, reach, cell, start, nx, ny, xs, ys, rs, js, width, ids, nbr, table):
    """``_search`` for every candidate, in parallel; returns the partner counts."""
    count = np.zeros(cand.shape[0], np.int64)
    for a in prange(cand.shape[0]):
        count[a] = _search(
            a, xy, cand, reach, cell, start, nx, ny, xs, ys, rs, js, width, ids, nbr, table
        )
    return count


@njit(inline=True)
def _search(a, xy, cand, reach, cell, start, nx, ny, xs, ys, rs, js, width, ids, nbr, table):
    """Partners of candidate ``a`` into ``table[a]``; returns how many (those past the
    table's width are counted, not written). ``xs, ys, rs, js``:
    position, reach and index in ``xy`` of the points in cell order (``order``), so each
    cell row of the 3 x 3 block is one contiguous run."""
    i = cand[a]
    xi = xy[i, 0]
    yi = xy[i, 1]
    ra = reach[a]
    cx, cy = cell[a] % nx, cell[a] // nx
    half = 0.5 * width
    n = 0
    for t in range(3 if ny >= 3 else ny):  # every cell row once, also when ny < 3
        qy = (cy + t - 1) % ny if ny >= 3 else t
        for s in range(start[qy * nx + max(cx - 1, 0)], start[qy * nx + min(cx + 1, nx - 1) + 1]):
            j = js[s]
            if j == i:
                continue
            rx = xs[s] - xi
            ry = ys[s] - yi
            if ry > half or ry < -half:  # the nearest periodic image
                ry -= width * math.floor(ry / width + 0.5)
            cut = 0.5 * (ra + rs[s])
            if rx * rx + ry * ry >= cut * cut:
                continue
            neighbour = False
            for k in range(6):
                if nbr[ids[i], k] == ids[j]:
                    neighbour = True
            if not neighbour:
                if n < table.shape[1]:
                    table[a, n] = j
                n += 1
    return n


@njit(parallel=True)
def contact_forces(p, b, law, pairs, want_virial):
    """Add contact forces to ``p.f`` for the candidates of ``pairs`` (their lists hold no
    lattice neighbours: those are ``slot_contacts``'); per candidate write the friction
    power dissipated (W, half of each pair) into ``pairs.power`` and the contact energy
    (J, half of ½ kn (l − r)² per pair) into ``pairs.energy``; with ``want_virial`` also
    Σ_j r_ij ⊗ f_ij as (xx, yy, xy) into ``pairs.virial`` (c, 3)."""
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
    for a in prange(cand.shape[0]):
        i = cand[a]
        xi = x0[i, 0] + u[i, 0]
        yi = x0[i, 1] + u[i, 1]
        fx = 0.0
        fy = 0.0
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
            px, py, pp, pe = pair_force(rx, ry, wx, wy, kn, mu, c_cap, spacing)
            pw += 0.5 * pp  # each pair is seen from both ends
            en += 0.5 * pe
            fx += px
            fy += py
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
        power[a] = pw
        energy[a] = en
        if want_virial:
            virial[a, 0] = wxx
            virial[a, 1] = wyy
            virial[a, 2] = wxy


@njit(parallel=True)
def candidate_state(x0, u, v, cand):
    """Positions x0 + u (m) and speeds |v| (m/s) of the candidates ``cand``: (c, 2), (c,)."""
    c = cand.shape[0]
    xy = np.empty((c, 2))
    speed = np.empty(c)
    for a in prange(c):
        i = cand[a]
        xy[a, 0] = x0[i, 0] + u[i, 0]
        xy[a, 1] = x0[i, 1] + u[i, 1]
        speed[a] = math.sqrt(v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
    return xy, speed


@njit(parallel=True)
def max_drift_ratio2(p, b, pairs):
    """Largest (displacement since the pair list was built / half its skin)² over the
    candidates: above 1, some pair may have come into contact unlisted."""
    x0 = b.x0
    u = p.u
    cand = pairs.cand
    ref = pairs.ref
    half_skin2 = pairs.half_skin2
    m = 0.0
    for a in prange(cand.shape[0]):
        i = cand[a]
        dx = x0[i, 0] + u[i, 0] - ref[a, 0]
        dy = x0[i, 1] + u[i, 1] - ref[a, 1]
        m = max(m, (dx * dx + dy * dy) / half_skin2[a])
    return m


@njit(parallel=True)
def slot_contacts(p, b, law, slots, virial, want_virial, dt, advance):
    """Contact between the two ends of every broken bond, from the slot table.

    A broken bond's partners touch from the step it breaks, before any pair-list
    rebuild: a stale list would let them overlap unseen and then push them apart with
    a large kn (l − r) at the next rebuild, creating energy. The bond vector is the
    lattice one, l n_k + u_j − u_i (no periodic image needed). Adds to ``p.f``; writes
    the friction power (W, half per pair) and contact energy (J, half per pair) of each
    particle with a broken bond into ``slots.power`` and ``slots.energy`` (and with
    ``want_virial`` Σ_j r_ij ⊗ f_ij as (xx, yy, xy) into ``virial`` (n, 3)); returns the
    total power, summed serially after the parallel loop so that it is the same for any
    thread count (a prange reduction's order follows the threads).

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
    """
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
    for i in prange(u.shape[0]):
        lost = np.int64(intact0[i]) & ~np.int64(intact[i])
        if lost == 0:
            continue
        fx, fy, mz, pw, en = _slot_particle(
            i, lost, u, v, omega, nbr, dirs, kn, mu, c_cap, spacing, virial, want_virial,
            stick, kt, dt, advance,
        )  # fmt: skip
        f[i, 0] += fx
        f[i, 1] += fy
        if spin:
            moment[i] += mz
        power[i] = pw
        energy[i] = en
    total = 0.0
    for i in range(power.shape[0]):  # serial: the same sum for 1 and 2 threads
        total += power[i]
    return total


@njit(inline=True)
def _slot_particle(
    i, lost, u, v, omega, nbr, dirs, kn, mu, c_cap, spacing, virial, want_virial, stick, kt,
    dt, advance,
):  # fmt: skip
    """Force (fx, fy), moment (the friction's, 0 without spin), friction power and
    contact energy of particle i's broken slots ``lost`` (``slot_contacts``)."""
    fx = 0.0
    fy = 0.0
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
                    px, py, pp, pe = pair_force(rx, ry, wx, wy, kn, mu, c_cap, spacing)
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
    return fx, fy, mz, pw, en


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

"""Contact of fast fragments, searched afresh every step instead of kept in the pair list.

A free particle flying at km/s (debris of the seed law's surface bonds; docs/model.md §5)
needs a pair-list skin of many l, or forces a rebuild every few steps. In the shattered
9.3 % scene at 800 ns, 23 of 5e5 candidates moved faster than 300 m/s (up to 3.4 km/s),
and they rebuilt the whole pair list (0.16 s) every second step.

So the candidates whose skin 2 |v| T would exceed ``contact.fast_skin`` (at most
``FAST_MAX`` of them, the fastest) stay out of the pair list. Each step, each of them
looks for partners

- among the slow candidates, in the 3 x 3 cells around it of a grid of their positions
  when the list was built. The cells are at least l + the largest slow half skin wide: a
  slow candidate drifts less than its half skin before the list is rebuilt, so one within
  l of the fast particle now sat within that distance of it then;
- among the other fast ones, directly.

The contact law is the pair list's (``contact.pair_force``), and so is the exclusion of
lattice neighbours (the slot table's). Both ends of each pair get their force, half the
friction power, half the contact energy and the pair's virial here, in a fixed serial
order, so the result does not depend on the thread count.
"""

from __future__ import annotations

import math

import numpy as np

from lsmshock.kernels import njit
from lsmshock.kernels.contact import pair_force, relative_velocity
from lsmshock.kernels.pairs import bin_cells
from lsmshock.kernels.records import cell_grid

FAST_MAX = 256  # fast candidates served here; any beyond (slower) keep a clipped skin


def fast_grid(ref, slow, cell_min, width):
    """Cells of the slow candidates' positions ``ref[slow]`` (m): cells at least
    ``cell_min`` wide in x and y, periodic in y (period ``width``), by ``pairs.bin_cells``
    (a lone column may be narrower when all x lie closer: a fast particle is clipped
    into it). The narrowest grid the search allows (``cell_min`` = l + the largest slow
    half skin); the solver instead reuses the pair list's wider cells
    (``pairs.build_pairs_cells``), and the tests check ``fast_contacts`` on both.

    Plain Python around the compiled ``bin_cells``: the grid is made by
    ``records.cell_grid``, as everywhere else. Returns a CellGrid: candidate positions of
    cell q = cy nx + cx are ``order[start[q]:start[q + 1]]``.
    """
    if slow.shape[0] == 0:
        return cell_grid(0.0, cell_min, 1, 1, np.zeros(2, np.int64), np.zeros(0, np.int64))
    xmin, cell_w, nx, ny, _, start, order = bin_cells(ref, slow, cell_min, width)
    return cell_grid(xmin, cell_w, nx, ny, start, slow[order])


@njit(inline=True)
def _touch(a, c, p, b, law, pairs, want_virial):
    """Contact of candidates a and c (positions in ``pairs.cand``) if closer than l and
    not lattice neighbours: forces on both, half the power and energy to each; returns
    the pair's friction power (W)."""
    x0 = b.x0
    u = p.u
    v = p.v
    f = p.f
    nbr = b.nbr
    power = pairs.power
    energy = pairs.energy
    virial = pairs.virial
    kn = law.kn
    mu = law.mu
    c_cap = law.c_cap
    spacing = b.spacing
    width = b.width
    i = pairs.cand[a]
    j = pairs.cand[c]
    rx = x0[j, 0] + u[j, 0] - x0[i, 0] - u[i, 0]
    ry = x0[j, 1] + u[j, 1] - x0[i, 1] - u[i, 1]
    ry -= width * math.floor(ry / width + 0.5)
    r2 = rx * rx + ry * ry
    if r2 >= spacing * spacing or r2 == 0.0:
        return 0.0
    for k in range(6):
        if nbr[i, k] == j:
            return 0.0
    omega = p.omega
    wx, wy = relative_velocity(v, omega, i, j, rx, ry)
    px, py, qx, qy, pp, pe = pair_force(rx, ry, wx, wy, kn, mu, c_cap, spacing)
    f[i, 0] += px
    f[i, 1] += py
    f[j, 0] -= px
    f[j, 1] -= py
    mz = 0.0
    if omega.shape[0] > 0:
        moment = p.moment
        mz = 0.5 * (rx * py - ry * px)
        moment[i] += mz
        moment[j] += mz
    friction = p.friction
    if friction.shape[0] > 0 and pp > 0.0:
        friction[i, 0] += qx
        friction[i, 1] += qy
        friction[i, 2] += mz
        friction[j, 0] -= qx
        friction[j, 1] -= qy
        friction[j, 2] += mz
    for e in (a, c):
        power[e] += 0.5 * pp
        energy[e] += 0.5 * pe
        if want_virial:
            virial[e, 0] += rx * px  # r_ji ⊗ f_j = r_ij ⊗ f_i
            virial[e, 1] += ry * py
            virial[e, 2] += 0.5 * (rx * py + ry * px)
    return pp


@njit()
def fast_contacts(p, b, law, pairs, want_virial):
    """Add the contacts of the fast candidates (``pairs.fast``: positions in
    ``pairs.cand``, searched in ``pairs.grid``) to ``p.f``, and add their power (W),
    energy (J) and, with ``want_virial``, virial (N m) to the per-candidate arrays
    ``contact_forces`` wrote; returns the friction power of these pairs (W)."""
    x0 = b.x0
    u = p.u
    cand = pairs.cand
    fast = pairs.fast
    width = b.width
    grid_x0, cell_w, nx, ny = pairs.grid.x0, pairs.grid.cell_w, pairs.grid.nx, pairs.grid.ny
    start, order = pairs.grid.start, pairs.grid.order
    total = 0.0
    for q in range(fast.shape[0]):
        a = fast[q]
        i = cand[a]
        xi = x0[i, 0] + u[i, 0]
        yi = x0[i, 1] + u[i, 1]
        if not (math.isfinite(xi) and math.isfinite(yi)):
            continue
        cx = min(max(int(math.floor((xi - grid_x0) / cell_w)), 0), nx - 1)
        cy = int((yi % width) / width * ny) % ny
        for t in range(3 if ny >= 3 else ny):  # every cell row once, also when ny < 3
            qy = (cy + t - 1) % ny if ny >= 3 else t
            for qx in range(max(cx - 1, 0), min(cx + 2, nx)):
                cell = qy * nx + qx
                for s in range(start[cell], start[cell + 1]):
                    total += _touch(a, order[s], p, b, law, pairs, want_virial)
        for q2 in range(q + 1, fast.shape[0]):
            total += _touch(a, fast[q2], p, b, law, pairs, want_virial)
    return total

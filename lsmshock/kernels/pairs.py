"""The contact pair list: which candidates (particles missing a bond) may touch which.

A counting sort bins the candidates into cells of at least the cutoff (numbered row by
row like the particles), and a parallel search lists, per candidate, the others within
the mean of their reaches l + s (s each candidate's skin), leaving out lattice
neighbours (their contact is kernels/contact.py's ``slot_contacts``). The order of the
list depends only on the cells, so the result does not depend on the thread count. The
list stays valid while every candidate has drifted less than half its skin
(``max_drift_ratio2``, checked every step by kernels/integrate.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from lsmshock.kernels import njit

TABLE_WIDE = 16  # partners per candidate in build_pairs' first search (more: a second)


@njit(parallel=True)
def bin_cells(xy, idx, cell_min, width):
    """Counting sort of the points ``xy[idx]`` (at least one) into cells at least
    ``cell_min`` wide in x and y, periodic in y (period ``width``), numbered row by row
    like the particles, at most ~one cell per point (a spread-out or blown-up set stays
    cheap).

    Returns (x_min, cell_w, nx, ny, cell, start, order): point s (``xy[idx[s]]``) is in
    cell ``cell[s]`` = cy nx + cx, and the points of cell q are ``order[start[q]:start[q +
    1]]`` (positions s in ``idx``, ascending within a cell). Each point's cell is found in
    parallel (its floating-point work: the division and the y modulo); the counts and the
    placement stay serial, so the order is the same for any thread count.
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
    for a in prange(c):
        i = idx[a]
        cx = min(int((xy[i, 0] - xmin) / cell_w), nx - 1)
        cy = int((xy[i, 1] % width) / width * ny) % ny
        cell[a] = cy * nx + cx
    start = np.zeros(nx * ny + 1, np.int64)
    for a in range(c):
        start[cell[a] + 1] += 1
    for q in range(nx * ny):
        start[q + 1] += start[q]
    order = np.empty(c, np.int64)
    fill = start[:-1].copy()
    for a in range(c):
        order[fill[cell[a]]] = a
        fill[cell[a]] += 1
    return xmin, cell_w, nx, ny, cell, start, order


def build_pairs(xy, cand, reach, width, ids, nbr):
    """(offsets, partners) of ``build_pairs_cells``: the pair list alone (tests use it).
    Plain Python: a cache of its Numba wrapper written on 2026-12-24 crashed every process
    that loaded it (fresh caches did not). The suspected cause is the pattern of Numba's
    open segfault-from-cache bugs, a cached serial function calling a parallel one
    (numba#8578, #4807), which run_steps and slot_contacts also follow without a crash
    seen; not confirmed."""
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

"""Damage maps, crack counts and fragments (lsmshock.analysis.damage) on hand-built lattices."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lsmshock.analysis.damage import (
    crack_counts,
    damage_by_segment,
    damage_grid,
    fragment_stats,
    fragments,
    fragments_removed,
)

# direction k = 60° k; (d_col for even rows, d_row); odd rows add +1 to the column of k=1,2,4,5
D_COL = np.array([1, 0, -1, -1, -1, 0])
ODD_ADD = np.array([0, 1, 1, 0, 1, 1])
D_ROW = np.array([0, 1, 1, 0, -1, -1])


def slot_table(n_cols: int, n_rows: int):
    """(neighbour (n, 6) int32, row (n,), col (n,)) of a triangular lattice, periodic in y,
    open in x; particle id = row * n_cols + col."""
    row, col = np.divmod(np.arange(n_rows * n_cols), n_cols)
    odd = (row % 2)[:, None]
    c = col[:, None] + D_COL + odd * ODD_ADD
    r = (row[:, None] + D_ROW) % n_rows
    nb = np.where((c >= 0) & (c < n_cols), r * n_cols + c, -1).astype(np.int32)
    return nb, row, col


def bits(mask6: np.ndarray) -> np.ndarray:
    return (mask6.astype(np.uint8) << np.arange(6, dtype=np.uint8)).sum(axis=1).astype(np.uint8)


def test_slot_table_is_symmetric():
    # the helper itself: slot k of i -> j implies slot k+3 of j -> i
    nb, _, _ = slot_table(8, 6)
    i, k = np.nonzero(nb >= 0)
    assert np.all(nb[nb[i, k], (k + 3) % 6] == i)


def test_damage_by_segment_is_lagrangian_and_masked():
    x0 = np.array([0.5, 1.5, 1.6, 2.5, 9.0])
    dmg = np.array([0.2, 0.4, 0.6, 1.0, 0.9])
    got = damage_by_segment(x0, dmg, [0, 1, 2, 3, 4])
    np.testing.assert_allclose(got, [0.2, 0.5, 1.0, np.nan])  # x0 = 9 outside: dropped
    mask = np.array([True, True, False, True, True])
    got = damage_by_segment(np.column_stack([x0, x0]), dmg, [0, 1, 2, 3, 4], mask=mask)
    np.testing.assert_allclose(got, [0.2, 0.4, 1.0, np.nan])  # wrong: 0.5 ignoring mask


def test_damage_grid_folds_y():
    W = 4.0
    x = np.array([0.5, 0.5, 1.5, 1.5])
    y = np.array([W + 0.1, -0.1, 1.0, 4.5])  # rows 0, 3, 1, 0 after folding
    d = np.array([1.0, 0.5, 0.2, 0.0])
    img = damage_grid(x, y, d, [0, 1, 2], [0, 1, 2, 3, 4], W)
    assert img.shape == (4, 2)
    # without folding y = 4.1 and -0.1 would drop out and cell (0, 0) would be NaN
    assert img[0, 0] == 1.0 and img[3, 0] == 0.5 and img[1, 1] == 0.2 and img[0, 1] == 0.0
    assert np.isnan(img[2]).all()


def test_crack_counts_each_bond_once_by_class():
    n_cols, n_rows = 14, 6
    nb, row, col = slot_table(n_cols, n_rows)
    n = len(nb)
    x = col + 0.5 * (row % 2)
    # grains: x < 3.75 | 3.75 < x < 8.75 | x > 8.75; the first GB low-angle, the second high
    grain = np.digitize(x, [3.75, 8.75])
    has = nb >= 0
    j = np.where(has, nb, 0)
    gi, gj = grain[:, None], grain[j]
    cls = np.where(gi == gj, 0, np.where(np.minimum(gi, gj) == 0, 1, 2)).astype(np.uint8)
    intact0_6 = has.copy()
    # a pair never bonded (e.g. across a void): absent on both sides
    p, q = 3 * n_cols + 6, 3 * n_cols + 7
    intact0_6[p, 0] = intact0_6[q, 3] = False
    state6 = intact0_6 & (cls == 0)  # break every GB bond ...
    # ... and the grain bonds of row 0 along x (slot 0 of row-0 particles and slot 3 of
    # their east neighbours) except those crossing a GB (already broken)
    east = (row == 0) & (col < n_cols - 1)
    state6[east, 0] = False
    state6[nb[east, 0], 3] = False
    out = crack_counts(nb, bits(intact0_6), bits(state6), cls)
    R, C = n_rows, n_cols
    # each vertical GB line is crossed by 2 bonds per row (one along x, one to the next row)
    assert out["broken_gb_low_angle"] == 2 * R
    assert out["broken_gb_high_angle"] == 2 * R
    assert out["intergranular"] == 4 * R
    assert out["transgranular"] == C - 1 - 2  # row-0 bonds along x, less the 2 GB ones
    assert out["broken_bonds"] == 4 * R + C - 3  # wrong (per slot): twice this
    assert out["bonds_initial"] == R * (C - 1) + R * (2 * C - 1) - 1
    # nothing broken -> zeros
    zero = crack_counts(nb, bits(intact0_6), bits(intact0_6), cls)
    assert zero["broken_bonds"] == 0 and zero["bonds_initial"] == out["bonds_initial"]
    assert n == R * C
    # only the bonds with both ends in the mask (the sample, not the flyer): the first
    # grain (x < 3.75) masked out leaves the high-angle GB and the transgranular bonds
    # of row 0 right of x = 3.75 (a mask applied to one end only would keep the low GB)
    inside = grain > 0
    part = crack_counts(nb, bits(intact0_6), bits(state6), cls, inside)
    assert part["broken_gb_low_angle"] == 0 and part["broken_gb_high_angle"] == 2 * R
    assert part["transgranular"] == int(np.sum(east & inside & inside[j[:, 0]] & (cls[:, 0] == 0)))


def cut_lattice(n_cols=30, n_rows=10):
    """Lattice with every bond crossing x = 9.75 and x = 19.75 broken."""
    nb, row, col = slot_table(n_cols, n_rows)
    x = col + 0.5 * (row % 2)
    part = np.digitize(x, [9.75, 19.75])
    j = np.where(nb >= 0, nb, 0)
    state6 = (nb >= 0) & (part[:, None] == part[j])
    return nb, state6, row, col


def test_fragments_known_components():
    nb, state6, row, col = cut_lattice()
    labels, sizes = fragments(nb, bits(state6), np.ones(len(nb), bool))
    np.testing.assert_array_equal(sizes, [100, 100, 100])  # wrong (cuts ignored): [300]
    assert len(np.unique(labels[col < 10])) == 1
    assert labels[0] != labels[15] != labels[29]
    # isolate particle p: break all its bonds on both sides -> a size-1 fragment
    p = 4 * 30 + 25
    state6[p, :] = False
    for k in range(6):
        state6[nb[p, k], (k + 3) % 6] = False
    labels, sizes = fragments(nb, bits(state6), np.ones(len(nb), bool))
    np.testing.assert_array_equal(sizes, [100, 100, 99, 1])
    assert labels[p] == 3 and sizes[labels[p]] == 1
    np.testing.assert_array_equal(np.bincount(labels), sizes)


def test_fragments_respect_the_mask():
    nb, state6, row, col = cut_lattice()
    # masking out column 15 splits the middle part into columns 10-14 and 16-19
    # (the gap from x = 14.5 to 16 is longer than l); outside the mask -> -1
    mask = col != 15
    labels, sizes = fragments(nb, bits(state6), mask)
    np.testing.assert_array_equal(sizes, [100, 100, 50, 40])  # wrong (mask ignored): 3 parts
    assert np.all(labels[~mask] == -1) and np.all(labels[mask] >= 0)
    keep = fragments_removed(labels, sizes, 60)
    np.testing.assert_array_equal(keep, mask & ((col < 10) | (col >= 20)))
    none = fragments(nb, bits(state6), np.zeros(len(nb), bool))
    assert np.all(none[0] == -1) and len(none[1]) == 0


def test_fragment_stats():
    s = fragment_stats(np.array([100, 5, 3, 2, 1, 1, 1]), min_size=3)
    assert s["n_fragments"] == 7 and s["n_at_least_min_size"] == 3 and s["largest"] == 100
    assert s["median"] == 2.0
    assert s["largest_fraction"] == pytest.approx(100 / 113)
    # bins [1,2) [2,4) [4,8) [8,16) [16,32) [32,64) [64,128)
    np.testing.assert_array_equal(s["hist_edges"], [1, 2, 4, 8, 16, 32, 64, 128])
    np.testing.assert_array_equal(s["hist_counts"], [3, 2, 1, 0, 0, 0, 1])
    # a power of two sits at the left edge of its bin (wrong: the closed last bin of
    # np.histogram would take 4 into [2, 4])
    np.testing.assert_array_equal(fragment_stats(np.array([4]))["hist_counts"], [0, 0, 1])
    e = fragment_stats(np.zeros(0, np.int64))
    assert e["n_fragments"] == 0 and e["largest"] == 0 and math.isnan(e["median"])

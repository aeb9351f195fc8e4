"""Void tracking, free area, collapse per segment, shielded region (lsmshock.analysis.voids)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from lsmshock.analysis.voids import (
    collapse_by_segment,
    collapse_transition,
    collapsed,
    current_centres,
    free_area_ratio,
    region_damage,
    rim_particles,
    shielded_from_collapse,
    shielded_from_damage,
)

L = 1e-6  # lattice spacing
H = L * math.sqrt(3) / 2
COVER, PIXEL = 0.6 * L, 0.1 * L


def lattice(n_cols: int, n_rows: int) -> np.ndarray:
    """(n, 2) sites: rows along x at y = r h, odd rows shifted by l/2."""
    r, c = np.divmod(np.arange(n_rows * n_cols), n_cols)
    return np.column_stack([(c + 0.5 * (r % 2)) * L, r * H])


def inside(p: np.ndarray, c, d: float, width: float) -> np.ndarray:
    dy = np.mod(p[:, 1] - c[1] + width / 2, width) - width / 2
    return (p[:, 0] - c[0]) ** 2 + dy**2 < (d / 2) ** 2


N_COLS, N_ROWS = 120, 60
WIDTH = N_ROWS * H
D = 12.4 * L  # no lattice distance equals d/2 or d/2 + rim: no rounding ties
# centres on even-row lattice sites; void 0 crosses the periodic edge y = 0
CENTRES = np.array([[20 * L, 2 * H], [20 * L, 30 * H], [55 * L, 16 * H], [90 * L, 40 * H]])
DIAMS = np.full(len(CENTRES), D)
FILLED = np.array([False, True, False, True])
SHIFT = np.array([37.3e-6, 11.1e-6])


@pytest.fixture(scope="module")
def scene():
    full = lattice(N_COLS, N_ROWS)
    holes = np.zeros(len(full), bool)
    for c in CENTRES:
        holes |= inside(full, c, D, WIDTH)
    x0 = full[~holes]
    rng = np.random.default_rng(1)
    # fill: a jittered lattice patch, compressed 5 % in x, in each filled hole
    patch = []
    for c, f in zip(CENTRES, FILLED, strict=True):
        if f:
            p = full[inside(full, c, D + 2 * L, WIDTH)].copy()
            p[:, 0] = c[0] + 0.95 * (p[:, 0] - c[0])
            patch.append(p + rng.uniform(-0.05 * L, 0.05 * L, p.shape))
    now = np.vstack([x0, *patch]) + SHIFT  # rigid shift, y NOT wrapped
    return x0, now


def test_rim_is_the_periodic_annulus():
    x0 = lattice(N_COLS, N_ROWS)
    x0 = x0[~inside(x0, CENTRES[0], D, WIDTH) & ~inside(x0, CENTRES[1], D, WIDTH)]
    rims = rim_particles(x0, CENTRES[:2], DIAMS[:2], WIDTH, 2.3 * L)
    for c, rim in zip(CENTRES[:2], rims, strict=True):
        dy = np.mod(x0[:, 1] - c[1] + WIDTH / 2, WIDTH) - WIDTH / 2
        r = np.hypot(x0[:, 0] - c[0], dy)
        np.testing.assert_array_equal(rim, np.flatnonzero((r >= D / 2) & (r <= D / 2 + 2.3 * L)))
    # voids 0 (across y = 0) and 1 sit on equivalent sites: same rim size. A non-periodic
    # search would give void 0 roughly half the rim.
    assert len(rims[0]) == len(rims[1]) > 40


def test_rim_mask_restricts_candidates():
    x0 = lattice(N_COLS, N_ROWS)
    mask = x0[:, 0] >= 20 * L
    (rim,) = rim_particles(x0, CENTRES[1:2], DIAMS[1:2], WIDTH, 2 * L, mask=mask)
    assert len(rim) > 0 and np.all(mask[rim])  # wrong: ignoring the mask takes x < 20 l too


def test_centres_follow_rigid_shift_and_compression(scene):
    x0, now = scene
    rims = rim_particles(x0, CENTRES, DIAMS, WIDTH, 2.3 * L)
    got = current_centres(now[: len(x0)], x0, rims, CENTRES)
    np.testing.assert_allclose(got, CENTRES + SHIFT, atol=1e-12)
    # a y-wrapped copy of the positions gives the same centres when width_m is passed
    wrapped = now[: len(x0)].copy()
    wrapped[:, 1] = np.mod(wrapped[:, 1], WIDTH)
    got_w = current_centres(wrapped, x0, rims, CENTRES, width_m=WIDTH)
    np.testing.assert_allclose(got_w, CENTRES + SHIFT, atol=1e-12)
    # uniform 10 % compression about x = 0: a centre moves to 0.9 cx (the rim is
    # symmetric about it); an unweighted mean over all particles would not
    squeezed = x0 * [0.9, 1.0]
    got_c = current_centres(squeezed, x0, rims, CENTRES)
    np.testing.assert_allclose(got_c[:, 0], 0.9 * CENTRES[:, 0], atol=0.02 * L)


def test_fill_and_shift_flags_exactly_the_filled_voids(scene):
    x0, now = scene
    rims = rim_particles(x0, CENTRES, DIAMS, WIDTH, 2.3 * L)
    r0 = free_area_ratio(x0, CENTRES, DIAMS, WIDTH, COVER, PIXEL)
    # fresh void: a little under 1 (rim particles cover ~l/2 inside d/2): ((6-0.5)/6)^2 ~ 0.84
    assert np.all((r0 > 0.75) & (r0 < 0.95))
    c_now = current_centres(now[: len(x0)], x0, rims, CENTRES)
    r1 = free_area_ratio(now, c_now, DIAMS, WIDTH, COVER, PIXEL)
    np.testing.assert_array_equal(collapsed(r0, r1), FILLED)
    assert np.all(r1[FILLED] < 0.02)  # compressed jittered lattice: ~0
    # an unfilled void keeps its ratio (wrong: a missed periodic image or an unshifted
    # centre would change void 0's ratio by far more)
    np.testing.assert_allclose(r1[~FILLED], r0[~FILLED], atol=0.02)
    # centres not moved with the material (37 µm shift): void 3's old place is intact
    # lattice now (~0), i.e. a tracker that ignores the motion reads a collapse
    assert free_area_ratio(now, CENTRES[3:], DIAMS[3:], WIDTH, COVER, PIXEL)[0] < 0.5 * r0[3]


def test_free_area_normalisation():
    c = np.array([[50 * L, 20 * L]])
    # no particles: ratio = window^2 exactly (wrong: dividing by the window area gives 1)
    far = np.array([[500 * L, 0.0]])
    assert free_area_ratio(far, c, [D], 100 * L, COVER, PIXEL, window=1.5)[0] == 2.25
    # a dense half-plane x >= cx covers the disc for x > cx - cover: the free area is the
    # circular segment x < cx - a of radius R: R^2 acos(a/R) - a sqrt(R^2 - a^2)
    g = np.arange(-160, 161) * 0.05 * L
    gx, gy = np.meshgrid(g[g >= 0], g)
    half = np.column_stack([gx.ravel(), gy.ravel()]) + c
    R, a = D / 2, COVER
    want = (R * R * math.acos(a / R) - a * math.sqrt(R * R - a * a)) / (math.pi * R * R)
    got = free_area_ratio(half, c, [D], 100 * L, COVER, PIXEL)[0]
    assert abs(got - want) < 0.01


def test_collapsed_threshold_and_nan():
    got = collapsed([0.8, 0.8, 0.8, np.nan], [0.39, 0.41, 0.0, 0.0], threshold=0.5)
    np.testing.assert_array_equal(got, [True, False, True, False])


EDGES = np.linspace(0, 1.6e-3, 17)  # 16 segments of 100 µm
LENGTH = 1.6e-3


def voids_every_segment(n_per=3):
    return np.repeat(0.5 * (EDGES[:-1] + EDGES[1:]), n_per) + np.tile(
        np.linspace(-30e-6, 30e-6, n_per), 16
    )


def test_collapse_by_segment_counts_and_nan():
    vx = np.array([10e-6, 20e-6, 150e-6, 1.55e-3, 1.6e-3])
    flag = np.array([True, False, True, False, True])
    seg = collapse_by_segment(vx, flag, EDGES)
    assert list(seg["n_voids"][[0, 1, 15]]) == [2, 1, 2]
    assert list(seg["n_collapsed"][[0, 1, 15]]) == [1, 1, 1]
    np.testing.assert_allclose(seg["r_collapse"][[0, 1, 15]], [0.5, 1.0, 0.5])
    assert np.all(np.isnan(seg["r_collapse"][2:15]))  # wrong: 0 for empty segments
    assert seg["n_voids"].sum() == 5  # x = L falls in the last segment


@pytest.mark.parametrize("as_frame", [False, True])
def test_shielded_clean_boundary(as_frame):
    vx = voids_every_segment()
    seg = collapse_by_segment(vx, vx < 0.7e-3, EDGES)
    seg = pd.DataFrame(seg) if as_frame else seg
    b, s = shielded_from_collapse(seg, LENGTH)
    assert (b, s) == pytest.approx((0.7e-3, 0.9e-3), abs=1e-12)
    assert isinstance(b, float) and isinstance(s, float)


def test_shielded_none_all_and_no_voids():
    vx = voids_every_segment()
    assert shielded_from_collapse(collapse_by_segment(vx, vx < 0, EDGES), LENGTH) == (0.0, LENGTH)
    b, s = shielded_from_collapse(collapse_by_segment(vx, vx >= 0, EDGES), LENGTH)
    assert (b, s) == pytest.approx((LENGTH, 0.0), abs=1e-15)
    b, s = shielded_from_collapse(collapse_by_segment([], np.zeros(0, bool), EDGES), LENGTH)
    assert math.isnan(b) and math.isnan(s)


def test_shielded_skips_empty_segments_and_half_segment_counts():
    # voids only in segments 0-2 and 10-15; 0-2 collapsed: the boundary is the rear edge
    # of segment 2 (wrong: 1.0 mm, the front of the next segment holding voids)
    vx = voids_every_segment()
    keep = (vx < 0.3e-3) | (vx > 1.0e-3)
    vx = vx[keep]
    b, _ = shielded_from_collapse(collapse_by_segment(vx, vx < 0.3e-3, EDGES), LENGTH)
    assert b == pytest.approx(0.3e-3, abs=1e-12)
    # a segment at exactly r = level counts as collapsed (the ">= level" of the scan rule)
    vx = np.repeat(0.5 * (EDGES[:-1] + EDGES[1:]), 2)
    flag = vx < 0.4e-3
    flag[8] = True  # segment 4 (0.4-0.5 mm): 1 of 2
    b, _ = shielded_from_collapse(collapse_by_segment(vx, flag, EDGES), LENGTH)
    assert b == pytest.approx(0.5e-3, abs=1e-12)


def test_shielded_ignores_an_isolated_collapse_near_the_rear():
    vx = voids_every_segment()
    flag = vx < 0.7e-3
    flag[-1] = True  # one void at ~1.58 mm collapsed (e.g. a reflected wave)
    b, s = shielded_from_collapse(collapse_by_segment(vx, flag, EDGES), LENGTH)
    # a plain rear scan would give boundary 1.6 mm, shielded length 0
    assert (b, s) == pytest.approx((0.7e-3, 0.9e-3), abs=1e-12)


def test_shielded_from_damage_cases():
    mid = 0.5 * (EDGES[:-1] + EDGES[1:])
    dmg = np.where(mid < 0.9e-3, 0.4, 0.02)
    assert shielded_from_damage(dmg, EDGES, LENGTH, 0.1) == pytest.approx((0.9e-3, 0.7e-3))
    # dense, damaged everywhere: no shielded region
    b, s = shielded_from_damage(np.full(16, 0.1), EDGES, LENGTH, 0.05)
    assert (b, s) == pytest.approx((LENGTH, 0.0), abs=1e-15)
    # nothing damaged: all shielded
    assert shielded_from_damage(np.zeros(16), EDGES, LENGTH, 0.05) == (0.0, LENGTH)
    # spall-like damage in the rear segment only, and an empty (NaN) segment: ignored
    d2 = dmg.copy()
    d2[15], d2[3] = 0.3, np.nan
    assert shielded_from_damage(d2, EDGES, LENGTH, 0.1) == pytest.approx((0.9e-3, 0.7e-3))
    b, s = shielded_from_damage(np.full(16, np.nan), EDGES, LENGTH, 0.1)
    assert math.isnan(b) and math.isnan(s)


def test_region_damage_means_and_mask():
    x = np.linspace(0, LENGTH, 1601)
    dmg = np.where(x < 0.9e-3, 0.4, 0.02)
    x0 = np.column_stack([x, np.zeros_like(x)])
    # a flyer particle at x < 0 with damage 1 is outside the sample mask (wrong: counts it)
    x0 = np.vstack([x0, [[-5e-6, 0.0]]])
    dmg = np.append(dmg, 1.0)
    mask = np.append(np.ones(len(x), bool), False)
    front, back = region_damage(x0, dmg, 0.9e-3, mask)
    assert (front, back) == pytest.approx((0.4, 0.02))
    front, back = region_damage(x0, dmg, 0.0, mask)  # all shielded
    assert math.isnan(front) and back == pytest.approx(np.mean(dmg[:-1]))


def test_collapse_transition_seen_from_the_rear():
    """docs/model.md §8 literally: from the rear, where r_collapse first leaves 0 and where it
    first reaches 1 (segments without voids skipped)."""
    edges = np.arange(0.0, 0.9e-3, 0.1e-3)  # 8 segments
    r = [1, 1, 0.8, 0.6, 0.4, 0.2, 0, 0]
    n = np.full(8, 5)
    seg = {
        "segment_start_m": edges[:-1],
        "segment_end_m": edges[1:],
        "n_voids": n,
        "n_collapsed": (np.array(r) * n).astype(int),
    }
    t = collapse_transition(seg)
    assert t["rise_start_x_m"] == pytest.approx(0.6e-3)  # rear edge of the r = 0.2 segment
    assert t["rise_end_x_m"] == pytest.approx(0.2e-3)  # rear edge of the last r = 1 segment
    seg["n_collapsed"] = np.zeros(8, int)
    assert np.isnan(collapse_transition(seg)["rise_start_x_m"])

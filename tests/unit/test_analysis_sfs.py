"""The SFS front (``analysis.sfs_front``): the deformation wave found in the damage.

Synthetic damage profiles with a known front: a shattered region (damage 0.6) that grows
at a known speed and stops at a known place, with a weakly damaged sample ahead of it and
an isolated collapsing void further on.
"""

from __future__ import annotations

import numpy as np
import pytest

from lsmshock.analysis.sfs_front import analyze_sfs, front_position, smooth, track

L = 1.6e-3
EDGES = np.arange(0, L + 1e-9, 1e-5)
CENTRES = 0.5 * (EDGES[1:] + EDGES[:-1])
TIMES = np.arange(0, 801e-9, 10e-9)
SPEED, STOP_T = 4000.0, 130e-9  # it stops at 0.52 mm
OPTS = {"level": 0.2, "smoothing_m": 5e-5, "gap_m": 1e-4, "stall_m": 5e-5, "sample_length_m": L}


def _profiles(stop_t: float = STOP_T, speed: float = SPEED) -> np.ndarray:
    out = []
    for t in TIMES:
        front = speed * min(t, stop_t)
        d = np.where(CENTRES < front, 0.6, 0.02)
        d[(CENTRES > 1.1e-3) & (CENTRES < 1.15e-3)] = 0.9  # a void collapsing alone
        out.append(d)
    return np.array(out)


def test_the_front_is_found_where_the_damage_ends_and_stops_where_it_stopped():
    table, s = analyze_sfs(TIMES, _profiles(), EDGES, **OPTS)
    x = table["sfs_front_x0_m"]
    expected = SPEED * np.minimum(TIMES, STOP_T)
    assert np.abs(x - expected).max() <= 2e-5  # within the bins the smoothing spans
    assert s["sfs_speed_m_s"] == pytest.approx(SPEED, rel=0.05)
    assert s["sfs_stop_x0_m"] == pytest.approx(SPEED * STOP_T, abs=6e-5)
    assert STOP_T - 20e-9 <= s["sfs_stop_time_s"] <= STOP_T + 10e-9
    assert not s["sfs_reached_rear"]
    # the isolated void ahead of the front does not count as the front
    assert s["sfs_max_x0_m"] < 0.6e-3


def test_a_front_that_runs_to_the_rear_does_not_stop():
    _, s = analyze_sfs(
        TIMES,
        _profiles(stop_t=1.0, speed=3000.0),
        EDGES,
        **OPTS,
    )
    assert s["sfs_reached_rear"]
    assert s["sfs_stop_x0_m"] is None


def test_a_front_still_moving_at_the_last_frame_has_not_stopped():
    x = np.linspace(0, 1e-3, 20)
    s = track(np.arange(20) * 1e-8, x, sample_length_m=L, stall_m=2e-5, rear_margin_m=2e-5)
    assert s["sfs_stop_x0_m"] is None
    assert s["sfs_speed_m_s"] == pytest.approx(1e-3 / 19e-8)


def test_weak_damage_everywhere_is_no_front():
    d = np.full((len(TIMES), len(CENTRES)), 0.1)
    table, s = analyze_sfs(TIMES, d, EDGES, **OPTS)
    assert np.all(table["sfs_front_x0_m"] == 0)
    assert s["sfs_speed_m_s"] is None and s["sfs_stop_x0_m"] is None


def test_front_position_and_smoothing():
    edges = np.arange(10) * 1.0
    d = np.array([0.5, 0.5, 0.1, 0.5, 0.5, 0.1, 0.1, 0.5, 0.5])
    assert front_position(d, edges, 0.2, gap_bins=1) == 2.0  # any dip ends it
    assert front_position(d, edges, 0.2, gap_bins=2) == 5.0  # a 1-bin dip is bridged
    assert front_position(d, edges, 0.2, gap_bins=3) == 9.0  # and a 2-bin one
    lead = np.array([0.1, 0.5, 0.5, 0.1, 0.1, 0.1, 0.1, 0.1])
    assert front_position(lead, edges[:9], 0.2, gap_bins=2) == 3.0  # a thin face layer
    assert front_position(lead, edges[:9], 0.2, gap_bins=1) == 0.0
    assert front_position(np.array([0.5, np.nan, 0.5]), edges[:4], 0.2, 1) == 1.0
    assert front_position(np.full(4, 0.1), edges[:5], 0.2, 3) == 0.0
    s = smooth(np.array([0.0, 0.0, 3.0, 0.0, np.nan]), 3)
    np.testing.assert_allclose(s, [0.0, 1.0, 1.0, 1.5, 0.0])

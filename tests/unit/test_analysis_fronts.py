"""Wave profiles and front tracking on synthetic data of known answer (docs/model.md §6, §8).

Frames as a run writes them: bins of 2 µm from −200 µm to 1600 µm (the sample spans
[0, 1.6 mm]), one every 20 ns up to 800 ns. Elastic steps ring like a linear lattice
(integral of the Airy function: 27 % overshoot, a few µm wide, widening as t^(1/3)), and
every profile carries 5 % multiplicative plus a small additive noise (porous samples).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.special import airy

from lsmshock.analysis.fronts import analyze_fronts, find_steps, summarise_fronts, track_fronts
from lsmshock.analysis.profiles import profile_edges, wave_profile

RHO = 5000.0
L = 1600e-6
EDGES = profile_edges(-200e-6, L, 2e-6)
X = 0.5 * (EDGES[:-1] + EDGES[1:])
T = np.arange(1, 41) * 20e-9  # 20 ns ... 800 ns
DT = 20e-9

# F(z) = ∫_z^∞ Ai(u) du: 0 ahead (z > 0), 1 far behind, first overshoot 1.27 at z ≈ −1
_Z = np.linspace(-300.0, 12.0, 200_001)
_AI = airy(_Z)[0]
_F = np.concatenate([np.cumsum((0.5 * (_AI[1:] + _AI[:-1]) * np.diff(_Z))[::-1])[::-1], [0.0]])


def ringing_step(x, x0, t):
    width = 1.5e-6 * (t / 100e-9) ** (1 / 3)
    return np.interp((x - x0) / width, _Z, _F, left=1.0, right=0.0)


def smooth_step(x, x0, width=4e-6):
    return 0.5 * (1 - np.tanh((x - x0) / width))


def release(x, head, length=300e-6):
    """1 ahead of the release head, falling linearly to 0 over length behind it."""
    return np.clip(1 - (head - x) / length, 0, 1)


def frames(c, hel, d=None, hugoniot=None, decay=None, noise=0.05, seed=0):
    """(σxx (nframes, nbins) tension positive, vx) of a precursor at c to hel, optionally a
    deformation wave at d to hugoniot whose jump decays linearly to 0 over decay=(t0, t1)."""
    rng = np.random.default_rng(seed)
    sig, vel = [], []
    for t in T:
        u1 = hel / (RHO * c)
        shape = ringing_step(X, c * t, t)
        s, u = hel * shape, u1 * shape
        if d is None:
            r = release(X, c * (t - 60e-9))
        else:
            jump = hugoniot - hel
            if decay is not None:
                jump *= np.clip((decay[1] - t) / (decay[1] - decay[0]), 0, 1)
            u2 = u1 + jump / (RHO * (d - u1))  # momentum jump condition across the front
            f = smooth_step(X, d * t)
            s, u = s + jump * f, u + (u2 - u1) * f
            r = release(X, d * t - 150e-6)
        s, u = s * r, u * r
        s = s + rng.normal(size=len(X)) * (noise * s + 0.005 * (hugoniot or hel))
        u = u + rng.normal(size=len(X)) * noise * u
        sig.append(-s)
        vel.append(u)
    return np.array(sig), np.array(vel)


# --- profiles -----------------------------------------------------------------------


def test_profile_edges_cover_the_range():
    e = profile_edges(-200e-6, 1600e-6, 2e-6)
    assert len(e) == 901  # an off-by-one (ceil of an exact multiple) gives 902
    assert e[0] == -200e-6 and e[-1] == pytest.approx(1600e-6)
    np.testing.assert_allclose(np.diff(e), 2e-6)
    e = profile_edges(0.0, 5e-6, 2e-6)  # not a multiple: the last bin reaches past x_max
    np.testing.assert_allclose(e, [0, 2e-6, 4e-6, 6e-6])
    with pytest.raises(ValueError):
        profile_edges(0.0, 1e-6, 0.0)


def test_wave_profile_area_average_and_particle_means():
    # bins of Δx = 2 µm on a width W = 3 µm: a strip of 6 µm²; A = 1.5 µm², so 4 particles
    # fill a bin. Bin 0: 4 particles (full), bin 1: 2 (half empty), bin 2: none.
    edges = np.array([0.0, 2e-6, 4e-6, 6e-6])
    x = np.array([0.5, 1.0, 1.5, 1.9, 2.5, 3.5, 7.0, 3.0]) * 1e-6  # 7 µm: outside
    sxx = np.array([-1, -2, -3, -2, -2, -2, -9, -50.0]) * 1e9
    stress = np.stack([sxx, 0.5 * sxx, np.zeros(8)], 1)
    vx = np.array([1, 2, 3, 6, 10, 20, 99, 500.0])
    velocity = np.stack([vx, np.full(8, 7.0)], 1)
    damage = np.array([0, 0, 0.5, 0.5, 1, 0, 1, 1.0])
    mask = np.array([True] * 7 + [False])  # the last particle is masked out
    p = wave_profile(x, stress, velocity, damage, edges, 3e-6, 1.5e-12, mask=mask)
    np.testing.assert_allclose(p["x_m"], [1e-6, 3e-6, 5e-6])
    # Σσ A / (Δx W): bin 0 −8 GPa · 1.5 / 6 = −2 GPa; bin 1 half empty: −1 GPa (a particle
    # mean would give −2 GPa); the empty bin carries no stress (0, not NaN)
    np.testing.assert_allclose(p["sigma_xx_pa"], [-2e9, -1e9, 0.0])
    np.testing.assert_allclose(p["sigma_yy_pa"], [-1e9, -0.5e9, 0.0])
    # particle means: 12/4 and 30/2 (an area average would give 3 and 7.5); NaN where empty
    np.testing.assert_allclose(p["vx_m_s"], [3.0, 15.0, np.nan])
    np.testing.assert_allclose(p["damage"], [0.25, 0.5, np.nan])
    np.testing.assert_array_equal(p["n_particles"], [4, 2, 0])


def test_wave_profile_at_full_size_is_the_histogram_of_its_particles():
    """A full-size frame (760 000 particles, float32 as frames.h5 stores them): the
    vectorised binning gives what np.histogram gives (no wall-clock bound: how fast it
    runs is the benchmarks' business, not a test's)."""
    n = 760_000
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1.6e-3, n).astype(np.float32)
    stress = rng.normal(size=(n, 3)).astype(np.float32)
    velocity = rng.normal(size=(n, 2)).astype(np.float32)
    damage = rng.uniform(size=n)
    w, a = 4e-4, 0.866e-12
    p = wave_profile(x, stress, velocity, damage, EDGES, w, a)
    xd = x.astype(np.float64)
    count, _ = np.histogram(xd, EDGES)
    assert p["n_particles"].sum() == n
    np.testing.assert_array_equal(p["n_particles"], count)
    dx = np.diff(EDGES)
    for key, col in (("sigma_xx_pa", 0), ("sigma_yy_pa", 1)):
        total, _ = np.histogram(xd, EDGES, weights=stress[:, col].astype(np.float64))
        np.testing.assert_allclose(p[key], total * a / (dx * w), rtol=1e-9, atol=1e-12)
    inside = count > 0
    for key, values in (("vx_m_s", velocity[:, 0]), ("damage", damage)):
        total, _ = np.histogram(xd, EDGES, weights=values.astype(np.float64))
        np.testing.assert_allclose(p[key][inside], total[inside] / count[inside], rtol=1e-9)


# --- fronts -------------------------------------------------------------------------


@pytest.mark.parametrize("smoothing_m", [6e-6, 0.0])
def test_single_ringing_step_speed_amplitude_and_no_deformation_wave(smoothing_m):
    sig, vx = frames(c=7220.0, hel=2e9)
    table, s = analyze_fronts(T, X, sig, vx, sample_length_m=L, smoothing_m=smoothing_m)
    # positions tracked to the front, not to the ringing: within a bin of c t
    inside = np.isfinite(table["precursor_x_m"])
    assert inside.sum() >= 10
    np.testing.assert_allclose(table["precursor_x_m"][inside], 7220 * T[inside], atol=2e-6)
    assert s["precursor_speed_m_s"] == pytest.approx(7220.0, rel=0.01)
    # a median over the plateau: the peak of the ringing would give ~2.5 GPa
    assert s["hel_pa"] == pytest.approx(2e9, rel=0.05)
    # the 27 % overshoot and the noise must not pass for a second wave
    assert np.isnan(table["deformation_x_m"]).all()
    assert s["deformation_speed_m_s"] is None and s["hugoniot_stress_pa"] is None
    assert s["deformation_vanish_time_s"] is None


def test_two_wave_structure():
    sig, vx = frames(c=7000.0, hel=1.5e9, d=3000.0, hugoniot=4e9)
    table, s = analyze_fronts(T, X, sig, vx, sample_length_m=L)
    assert s["precursor_speed_m_s"] == pytest.approx(7000.0, rel=0.02)
    # swapping the roles (taking the precursor once it left) gives a wrong speed here
    assert s["deformation_speed_m_s"] == pytest.approx(3000.0, rel=0.02)
    assert s["deformation_fit_frames"] >= 20
    assert s["hel_pa"] == pytest.approx(1.5e9, rel=0.05)
    assert s["hugoniot_stress_pa"] == pytest.approx(4e9, rel=0.05)
    u1 = 1.5e9 / (RHO * 7000)
    assert s["hugoniot_vx_m_s"] == pytest.approx(u1 + 2.5e9 / (RHO * (3000 - u1)), rel=0.05)
    # the wave runs out through the rear face: that is not a vanishing
    assert s["deformation_vanish_time_s"] is None and s["deformation_reached_rear"]


def test_deformation_wave_vanishes():
    t_vanish, d = 410e-9, 3000.0  # jump falls linearly from 310 ns to zero at 410 ns
    sig, vx = frames(c=7000.0, hel=1.5e9, d=d, hugoniot=4e9, decay=(310e-9, t_vanish))
    table, s = analyze_fronts(T, X, sig, vx, sample_length_m=L)
    assert abs(s["deformation_vanish_time_s"] - t_vanish) <= DT
    t_last = s["deformation_vanish_time_s"] - DT  # the last frame that still shows it
    assert s["deformation_vanish_x_m"] == pytest.approx(d * t_last, abs=6e-6)  # 3 bins
    # its last sighting lies before the true vanishing point, by less than two frames
    # (the jump drops below the detection threshold shortly before it reaches zero)
    assert d * (t_vanish - 2 * DT) <= s["deformation_vanish_x_m"] < d * t_vanish
    assert not s["deformation_reached_rear"]
    # never again after it vanished (the HEL plateau and the release remain)
    assert np.isnan(table["deformation_x_m"][T >= s["deformation_vanish_time_s"]]).all()


def _step_frame(t, xp, hel, xd=None, hug=None, bump=None):
    """A clean precursor at xp to hel, a step at xd to hug behind it, or a small bump."""
    s = hel * smooth_step(X, xp, 2e-6)
    if xd is not None:
        s = s + (hug - hel) * smooth_step(X, xd, 2e-6)
    if bump is not None:
        s = s + bump * (np.abs(X - (xp - 100e-6)) < 20e-6)
    return find_steps(t, X, -s * release(X, xp - 400e-6), np.zeros_like(X))


def test_thresholds_are_absolute_over_the_run():
    # early: a 4 GPa two-wave state; late: a weak 0.5 GPa precursor with a 0.15 GPa bump
    # behind it. With thresholds relative to each frame's own peak the bump would pass for
    # a deformation wave in the late frames.
    early = [_step_frame(t, 7000 * t, 1.5e9, 3000 * t, 4e9) for t in T[:5]]
    late = [_step_frame(t, 7000 * t, 0.5e9, bump=0.15e9) for t in T[5:10]]
    table = track_fronts(early + late)
    assert np.isfinite(table["deformation_x_m"][:5]).all()
    assert np.isnan(table["deformation_x_m"][5:]).all()
    np.testing.assert_allclose(table["precursor_x_m"], 7000 * T[:10], atol=2e-6)
    np.testing.assert_allclose(table["precursor_stress_pa"][5:], 0.5e9, rtol=0.02)


def test_fronts_only_move_forward():
    # the precursor reaches 980 µm and is gone (absorbed); then a step with quiet ground on
    # its right moves back (a release reflected from a free end): it is no precursor.
    # Without the forward-only rule it would be taken for one, at 900, 800, 700 µm.
    back = [900e-6, 800e-6, 700e-6]
    fs = [_step_frame(t, 7000 * t, 1.5e9) for t in T[:7]]
    fs += [_step_frame(t, x, 1.5e9) for t, x in zip(T[7:10], back, strict=True)]
    xp = track_fronts(fs)["precursor_x_m"]
    np.testing.assert_allclose(xp[:7], 7000 * T[:7], atol=2e-6)
    assert np.isnan(xp[7:]).all()
    # nor a deformation wave: with no precursor a deformation wave needs shocked ground
    # ahead (checked here without the tracking filter, which would also drop it)
    assert np.isnan(track_fronts(fs, min_track_frames=1)["deformation_x_m"]).all()


def test_a_lone_deformation_step_is_dropped_as_noise():
    # one frame in the middle shows a second step: not a track (min_track_frames = 2)
    fs = [_step_frame(t, 7000 * t, 1.5e9) for t in T[:6]]
    fs[3] = _step_frame(T[3], 7000 * T[3], 1.5e9, 3000 * T[3], 4e9)
    assert np.isnan(track_fronts(fs)["deformation_x_m"]).all()
    # without the tracking filter it is kept: the filter, not the picker, dropped it
    assert np.isfinite(track_fronts(fs, min_track_frames=1)["deformation_x_m"][3])


def test_a_deformation_track_must_move_forward_and_slower_than_the_precursor():
    # second steps in two consecutive frames, but 200 µm further back in the second one
    fs = [_step_frame(t, 7000 * t, 1.5e9) for t in T[:8]]
    fs[3] = _step_frame(T[3], 7000 * T[3], 1.5e9, 400e-6, 4e9)
    fs[4] = _step_frame(T[4], 7000 * T[4], 1.5e9, 200e-6, 4e9)
    assert np.isnan(track_fronts(fs)["deformation_x_m"]).all()
    # the same two at a steady 3000 m/s form a track
    fs[4] = _step_frame(T[4], 7000 * T[4], 1.5e9, 400e-6 + 3000 * DT, 4e9)
    xd = track_fronts(fs)["deformation_x_m"]
    np.testing.assert_allclose(xd[3:5], [400e-6, 460e-6], atol=2e-6)


def test_a_two_stage_rise_is_one_front():
    # a rise to 1.5 GPa and, 25 µm behind, on to 4 GPa: closer than min_separation_m
    fs = [_step_frame(t, 7000 * t, 1.5e9, 7000 * t - 25e-6, 4e9) for t in T[:6]]
    assert np.isnan(track_fronts(fs)["deformation_x_m"]).all()
    table = track_fronts(fs, min_separation_m=20e-6)  # what the separation rule removes
    np.testing.assert_allclose(table["deformation_x_m"], 7000 * T[:6] - 25e-6, atol=2e-6)


def test_speed_fit_inside_the_sample_and_robust_to_a_misidentified_frame():
    t = T[:12]
    x = 100e-6 + 5000.0 * t
    x[4] += 300e-6  # one frame took the wrong step
    table = {"time_s": t, "precursor_x_m": x, "deformation_x_m": np.full(12, np.nan)}
    table |= {k: np.full(12, 1e9) for k in ("precursor_stress_pa", "peak_stress_pa")}
    table |= {k: np.full(12, np.nan) for k in ("hugoniot_stress_pa", "hugoniot_vx_m_s")}
    s = summarise_fronts(table, sample_length_m=1e-3, rear_margin_m=20e-6)
    # frames up to x < 980 µm: t ≤ 160 ns, 8 frames, less the outlier; a plain fit over
    # all 8 gives ~4600 m/s, one over all 12 frames would include the ones past the rear
    assert s["precursor_fit_frames"] == 7
    assert s["precursor_speed_m_s"] == pytest.approx(5000.0, rel=1e-9)
    assert s["precursor_intercept_m"] == pytest.approx(100e-6, rel=1e-9)


def test_summary_has_none_not_nan():
    quiet = np.zeros((5, len(X)))
    table, s = analyze_fronts(T[:5], X, quiet, quiet, sample_length_m=L)
    assert np.isnan(table["precursor_x_m"]).all()
    json.dumps(s, allow_nan=False)  # a NaN anywhere raises
    assert s["precursor_speed_m_s"] is None and s["hel_pa"] is None
    assert summarise_fronts(track_fronts([]))["deformation_vanish_time_s"] is None


@pytest.mark.parametrize("strain", [0.0, 0.02])
def test_profile_of_a_uniformly_strained_lattice_is_flat(strain):
    """A triangular lattice compressed by ε along x under a uniform virial σ reads the
    Cauchy stress σ / (1 − ε) in every 2 µm bin when each particle is spread over its
    width l; put whole into the bin of its centre it shows a comb of ±25 % spikes (the
    bins hold 2 and 2.5 particles per row in turn), which biases medians low."""
    l = 1e-6
    rows, cols = 40, 600
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    x = ((c + 0.5 * (r % 2)) * l * (1 - strain)).ravel()
    n = len(x)
    stress = np.zeros((n, 3))
    stress[:, 0] = -5e9
    width, area = rows * l * math.sqrt(3) / 2, math.sqrt(3) / 2 * l * l
    edges = profile_edges(-10 * l, 500 * l, 2 * l)
    inside = slice(15, 240)  # bins well inside the lattice
    spread = wave_profile(x, stress, np.zeros((n, 2)), np.zeros(n), edges, width, area, None, l)
    got = spread["sigma_xx_pa"][inside]
    assert got == pytest.approx(-5e9 / (1 - strain), rel=0.006)
    whole = wave_profile(x, stress, np.zeros((n, 2)), np.zeros(n), edges, width, area)
    assert np.ptp(whole["sigma_xx_pa"][inside]) > 0.2 * 5e9  # the comb the spreading removes


def test_a_loaded_rear_face_is_not_a_front():
    """After the precursor leaves through an absorbing rear face the sample stays
    compressed up to x = L and empty beyond: a standing step with quiet 'ahead'. It must
    not be reported as a precursor (a detector without the x < L − margin rule reports
    it in every late frame, at x = L)."""
    L, x = 1.6e-3, np.arange(-200e-6, 1.8e-3, 2e-6) + 1e-6
    times = np.arange(0, 400e-9, 20e-9)
    sxx = np.zeros((len(times), len(x)))
    for k, t in enumerate(times):
        front = min(7000.0 * t, L)
        sxx[k] = np.where((x > 0) & (x < front), -2e9, 0.0)
    table, summary = analyze_fronts(times, x, sxx, np.zeros_like(sxx), sample_length_m=L)
    late = times > L / 7000.0 + 20e-9
    assert np.isnan(table["precursor_x_m"][late]).all()
    assert summary["precursor_speed_m_s"] == pytest.approx(7000.0, rel=0.01)


def test_hel_window_does_not_depend_on_a_distant_deformation_wave():
    # a 1.5 GPa precursor followed by a slow ramp; in frames 3-5 a deformation step stands
    # 200 µm behind it (further than the Hugoniot window): each frame's HEL is the same
    # window behind the precursor, so the summary HEL stays that of the frames without it.
    def ramp_frame(t, xd=None):
        xp = 7000 * t
        s = 1.5e9 * smooth_step(X, xp, 2e-6) + 0.5e9 * np.clip((xp - 20e-6 - X) / 300e-6, 0, 1)
        if xd is not None:
            s = s + 2e9 * smooth_step(X, xd, 2e-6)
        return find_steps(t, X, -s * release(X, xp - 600e-6), np.zeros_like(X))

    plain = [ramp_frame(t) for t in T[:8]]
    mixed = [ramp_frame(t, 7000 * t - 200e-6 if 3 <= k <= 5 else None) for k, t in enumerate(T[:8])]
    a, b = track_fronts(plain), track_fronts(mixed)
    assert np.isfinite(b["deformation_x_m"][3:6]).all()  # the step is found there
    np.testing.assert_allclose(b["precursor_stress_pa"], a["precursor_stress_pa"], rtol=1e-9)
    for table in (a, b):
        s = summarise_fronts(table, sample_length_m=L)
        assert s["hel_pa"] == pytest.approx(np.median(a["precursor_stress_pa"]), rel=1e-9)

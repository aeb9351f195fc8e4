"""Fronts in y-averaged profiles: elastic precursor, deformation wave, HEL, Hugoniot state,
and the vanishing of the deformation wave under the rarefaction (docs/model.md §6, §8, §9).

The shock runs along +x; s(x) = −σxx(x) ≥ 0 is the compressive stress (Pa) of a profile
(``profiles.wave_profile``). Two stages, because every threshold is absolute over the run:

1. ``find_steps`` (per frame, no thresholds). s is smoothed by a centred moving average
   over ``smoothing_m`` (odd number of bins; it damps the lattice's Airy ringing, a few
   µm long, and porous noise). The jump J(x) = s(x − h) − s(x + h), h = ``window_m``, is
   large where s steps up towards −x, i.e. at a compressive front moving +x. Candidates
   are the local maxima of J, non-maximum suppressed within 2h. A candidate's position
   is the half-height point: where s crosses (s(x − h) + s(x + h)) / 2 nearest the peak
   of J, linearly interpolated, so it follows the front itself rather than the ringing.
2. ``track_fronts`` (run level). S_ref = the run's peak smoothed s (or a given value);
   a step is significant when J ≥ ``min_jump_fraction`` · S_ref, and a state counts as
   quiet (unshocked) when its median s < ``quiet_fraction`` · S_ref. Medians are taken
   over windows of length w = ``hugoniot_window_m`` that start h away from a front.
   - precursor: the rightmost significant step whose ahead state, median s over
     [x + h, x + h + w], is quiet. Fronts only move forward, so a pick more than h behind
     the previous frame's precursor is dropped (a reflection, or the deformation wave
     once the precursor has left the profile). No front lies past ``x_max_m`` (L − the
     rear margin in ``analyze_fronts``): a loaded rear face steps to zero stress with
     nothing ahead, like a front that does not move.
   - deformation wave: the rightmost significant step at least ``min_separation_m``
     behind the precursor whose behind state, median over [x − h − w, x − h], exceeds its
     ahead state, median over [x + h, min(x + h + w, x_p − h)], by the significance
     threshold: ringing just behind the precursor and noise bumps on the plateau fail
     this test. With no precursor in the frame the ahead state must itself be shocked.
   - tracking: a deformation wave is kept only within a track of ≥ ``min_track_frames``
     consecutive frames in which it moves forward (Δx ≥ −h) and no faster than the
     precursor (Δx ≤ Δx_p + h): noisy porous profiles throw up lone, random steps.
   - HEL (``precursor_stress_pa``): median s over [x_p − h − w, x_p − h] behind the
     precursor, cut to the plateau [x_d + h, x_p − h] where a deformation wave is closer:
     one window whether or not a deformation wave is found (behind a precursor that a
     ramp follows, a window that depended on a detection flipped the HEL between runs).
   - Hugoniot stress and vx: medians of s and of vx over [x_d − h − w, x_d − h].
3. ``summarise_fronts``. Speeds are least-squares slopes of x(t) over the frames where a
   front is found inside the sample (x < L − ``rear_margin_m``), at least
   ``min_fit_frames``; gross misidentifications are dropped first (residual from a
   Theil–Sen line above max(``outlier_m``, 3 · 1.4826 · MAD)). HEL: median over the frames
   with the precursor inside the sample; Hugoniot values:
   medians over the frames with a deformation wave. The deformation wave has vanished
   when it was found in ≥ 2 frames and in none after its last one: the vanish time is that
   of the next frame, the vanish position its last position; a wave whose next expected
   position x_last + D Δt is past L − rear_margin_m reached the rear instead (None).

Defaults suit l = 1 µm and 2 µm bins. None (never NaN) marks a missing summary value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks
from scipy.stats import theilslopes

TABLE_COLUMNS = (
    "time_s",
    "precursor_x_m",
    "deformation_x_m",
    "precursor_stress_pa",
    "hugoniot_stress_pa",
    "hugoniot_vx_m_s",
    "deformation_jump_pa",
    "peak_stress_pa",
)


@dataclass(frozen=True)
class FrameSteps:
    """One frame's candidate compressive steps (``find_steps``)."""

    time_s: float
    x_m: np.ndarray  # bin centres (m), increasing
    s_pa: np.ndarray  # smoothed compressive stress −σxx (Pa)
    vx_m_s: np.ndarray  # vx profile (m/s), NaN in empty bins
    step_x_m: np.ndarray  # candidate front positions (half-height points, m)
    jump_pa: np.ndarray  # J at each candidate (Pa)
    window_m: float  # h (m)

    def median(self, a: float, b: float, values: np.ndarray | None = None) -> float:
        """NaN-ignoring median of s (or of ``values``) over bins with a ≤ x ≤ b."""
        i0 = np.searchsorted(self.x_m, a, side="left")
        i1 = np.searchsorted(self.x_m, b, side="right")
        v = (self.s_pa if values is None else values)[i0:i1]
        v = v[np.isfinite(v)]
        return float(np.median(v)) if len(v) else np.nan


def _moving_average(v: np.ndarray, n: int) -> np.ndarray:
    """Centred boxcar of n (odd) bins, NaN-aware, shorter windows at the ends."""
    ok = np.isfinite(v)
    kernel = np.ones(n)
    num = np.convolve(np.where(ok, v, 0.0), kernel, mode="same")
    den = np.convolve(ok.astype(np.float64), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, np.nan)


def find_steps(
    time_s: float,
    x_m: np.ndarray,
    sigma_xx_pa: np.ndarray,
    vx_m_s: np.ndarray,
    *,
    smoothing_m: float = 6e-6,
    window_m: float = 10e-6,
) -> FrameSteps:
    """Candidate compressive steps of one profile (x_m regular bin centres, σxx tension
    positive, vx); see the module docstring, stage 1."""
    x = np.asarray(x_m, dtype=np.float64)
    if x.ndim != 1 or len(x) < 2 or np.any(np.diff(x) <= 0):
        raise ValueError("x_m must be 1-D, increasing, with at least 2 bins")
    dx = float(np.median(np.diff(x)))
    n_s = max(1, int(round(smoothing_m / dx)))
    n_s += 1 - n_s % 2  # odd: a centred window
    nh = max(1, int(round(window_m / dx)))
    s = _moving_average(-np.asarray(sigma_xx_pa, dtype=np.float64), n_s)
    jump = np.full(len(x), np.nan)
    if len(x) > 2 * nh:
        jump[nh:-nh] = s[: -2 * nh] - s[2 * nh :]
    peaks, _ = find_peaks(np.nan_to_num(jump, nan=-1e300), distance=2 * nh)
    peaks = peaks[np.isfinite(jump[peaks]) & (jump[peaks] > 0)]
    xs = np.empty(len(peaks))
    for j, p in enumerate(peaks):
        mid = 0.5 * (s[p - nh] + s[p + nh])
        seg = s[p - nh : p + nh + 1]
        # down-crossings of the half height (s ≥ mid on the left, < mid on the right)
        c = np.flatnonzero((seg[:-1] >= mid) & (seg[1:] < mid))
        if len(c) == 0:
            xs[j] = x[p]
            continue
        i = p - nh + c[np.argmin(np.abs(c + 0.5 - nh))]
        xs[j] = x[i] + (s[i] - mid) / (s[i] - s[i + 1]) * (x[i + 1] - x[i])
    return FrameSteps(
        float(time_s), x, s, np.asarray(vx_m_s, dtype=np.float64), xs, jump[peaks], nh * dx
    )


def _ahead(f: FrameSteps, xc: float, xp: float, w: float) -> float:
    """Median s over [xc + h, xc + h + w], cut at xp − h when a precursor lies ahead."""
    h = f.window_m
    return f.median(xc + h, min(xc + h + w, xp - h) if np.isfinite(xp) else xc + h + w)


def _pick(
    f: FrameSteps, thr: float, quiet: float, w: float, sep: float, last_xp: float, x_max: float
):
    """(precursor x, deformation x) of one frame, NaN where none (module docstring)."""
    h = f.window_m
    sig = np.argsort(-f.step_x_m)
    # significant steps, right to left; none beyond x_max (a loaded sample's rear face,
    # with nothing ahead of it, is a step to zero but not a front)
    sig = sig[(f.jump_pa[sig] >= thr) & (f.step_x_m[sig] <= x_max)]
    xp = np.nan
    for xc in f.step_x_m[sig]:
        if f.median(xc + h, xc + h + w) < quiet:
            xp = xc if xc >= last_xp - h else np.nan
            break
    for xc in f.step_x_m[sig]:
        if np.isfinite(xp) and xc > xp - sep:
            continue
        ahead = _ahead(f, xc, xp, w)
        if not (np.isfinite(xp) or ahead >= quiet):
            continue
        if f.median(xc - h - w, xc - h) - ahead >= thr:
            return xp, xc
    return xp, np.nan


def _tracked(xd: np.ndarray, xp: np.ndarray, h: float, m: int) -> np.ndarray:
    """Frames whose deformation wave belongs to a track of ≥ m consecutive frames, each
    step moving forward (Δx_d ≥ −h) and no faster than the precursor (Δx_d ≤ Δx_p + h)."""
    det = np.isfinite(xd)
    if m <= 1:
        return det
    dxd, dxp = np.diff(xd), np.diff(xp)
    link = det[:-1] & det[1:] & (dxd >= -h) & ~(dxd > dxp + h)  # NaN Δx_p: no bound
    keep = np.zeros_like(det)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], link.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        keep[a : b + 1] |= b - a + 1 >= m  # b - a links join b - a + 1 frames
    return keep


def track_fronts(
    frames: Sequence[FrameSteps],
    *,
    min_jump_fraction: float = 0.1,
    quiet_fraction: float = 0.1,
    min_separation_m: float = 30e-6,
    hugoniot_window_m: float = 30e-6,
    min_track_frames: int = 2,
    reference_stress_pa: float | None = None,
    x_max_m: float = np.inf,
) -> dict[str, np.ndarray]:
    """Per-frame table (``TABLE_COLUMNS``, NaN where none), frames sorted by time; see the
    module docstring, stage 2."""
    frames = sorted(frames, key=lambda f: f.time_s)
    peaks = np.array([np.nanmax(f.s_pa) if np.isfinite(f.s_pa).any() else np.nan for f in frames])
    ref = reference_stress_pa
    if ref is None:
        ref = float(np.nanmax(peaks)) if np.isfinite(peaks).any() else 0.0
    thr, quiet, w = min_jump_fraction * ref, quiet_fraction * ref, hugoniot_window_m
    table = {k: np.full(len(frames), np.nan) for k in TABLE_COLUMNS}
    table["time_s"] = np.array([f.time_s for f in frames], dtype=np.float64)
    table["peak_stress_pa"] = peaks
    xp, xd = table["precursor_x_m"], table["deformation_x_m"]
    last_xp = -np.inf
    for k, f in enumerate(frames if ref > 0 else []):
        xp[k], xd[k] = _pick(f, thr, quiet, w, min_separation_m, last_xp, x_max_m)
        last_xp = max(last_xp, xp[k]) if np.isfinite(xp[k]) else last_xp
    if frames:
        xd[~_tracked(xd, xp, frames[0].window_m, min_track_frames)] = np.nan
    for k, f in enumerate(frames):
        h = f.window_m
        if np.isfinite(xp[k]):
            a = xp[k] - h - w
            if np.isfinite(xd[k]):  # a deformation wave closer than w: its plateau only
                a = max(a, xd[k] + h)
            b = xp[k] - h
            table["precursor_stress_pa"][k] = f.median(a, b)
        if np.isfinite(xd[k]):
            hug = f.median(xd[k] - h - w, xd[k] - h)
            table["hugoniot_stress_pa"][k] = hug
            table["hugoniot_vx_m_s"][k] = f.median(xd[k] - h - w, xd[k] - h, f.vx_m_s)
            table["deformation_jump_pa"][k] = hug - _ahead(f, xd[k], xp[k], w)
    return table


def _fit_line(t: np.ndarray, x: np.ndarray, min_frames: int, outlier_m: float):
    """(slope, intercept, frames used) of a least-squares x(t) after dropping gross
    outliers from a Theil–Sen line; (None, None, n) with fewer than min_frames."""
    if len(t) < max(2, min_frames):
        return None, None, len(t)
    slope = theilslopes(x, t).slope
    r = x - slope * t
    r = r - np.median(r)  # robust intercept (scipy's median(x) − slope median(t) is not)
    mad = 1.4826 * float(np.median(np.abs(r)))
    keep = np.abs(r) <= max(outlier_m, 3.0 * mad)
    if keep.sum() < max(2, min_frames):
        return None, None, int(keep.sum())
    slope, intercept = np.polyfit(t[keep], x[keep], 1)
    return float(slope), float(intercept), int(keep.sum())


def _median_or_none(v: np.ndarray) -> float | None:
    v = v[np.isfinite(v)]
    return float(np.median(v)) if len(v) else None


def summarise_fronts(
    table: dict[str, np.ndarray],
    *,
    sample_length_m: float | None = None,
    rear_margin_m: float = 20e-6,
    min_fit_frames: int = 3,
    outlier_m: float = 20e-6,
) -> dict[str, float | int | bool | None]:
    """Run summary of a ``track_fronts`` table; see the module docstring, stage 3."""
    t = np.asarray(table["time_s"], dtype=np.float64)
    x_rear = np.inf if sample_length_m is None else sample_length_m - rear_margin_m
    out: dict[str, float | int | bool | None] = {}
    for name in ("precursor", "deformation"):
        x = np.asarray(table[f"{name}_x_m"], dtype=np.float64)
        use = np.isfinite(x) & (x < x_rear)
        v, x0, n = _fit_line(t[use], x[use], min_fit_frames, outlier_m)
        out[f"{name}_speed_m_s"], out[f"{name}_intercept_m"] = v, x0
        out[f"{name}_fit_frames"], out[f"{name}_frames"] = n, int(np.isfinite(x).sum())
    xp, xd = table["precursor_x_m"], table["deformation_x_m"]
    hel_rows = np.isfinite(xp) & (xp < x_rear)
    out["hel_pa"] = _median_or_none(table["precursor_stress_pa"][hel_rows])
    out["hugoniot_stress_pa"] = _median_or_none(table["hugoniot_stress_pa"])
    hug = table["hugoniot_stress_pa"][np.isfinite(table["hugoniot_stress_pa"])]
    out["hugoniot_stress_max_pa"] = float(hug.max()) if len(hug) else None
    out["hugoniot_vx_m_s"] = _median_or_none(table["hugoniot_vx_m_s"])
    peak = table["peak_stress_pa"][np.isfinite(table["peak_stress_pa"])]
    out["peak_stress_pa"] = float(peak.max()) if len(peak) else None
    seen = np.flatnonzero(np.isfinite(xd))
    out["deformation_vanish_time_s"] = out["deformation_vanish_x_m"] = None
    out["deformation_reached_rear"] = False
    if len(seen) >= 2 and seen[-1] < len(t) - 1:
        last = seen[-1]
        speed = out["deformation_speed_m_s"] or 0.0
        if xd[last] + speed * (t[last + 1] - t[last]) < x_rear:
            out["deformation_vanish_time_s"] = float(t[last + 1])
            out["deformation_vanish_x_m"] = float(xd[last])
        else:
            out["deformation_reached_rear"] = True
    return out


def analyze_fronts(
    times_s: np.ndarray,
    x_m: np.ndarray,
    sigma_xx_pa: np.ndarray,
    vx_m_s: np.ndarray,
    *,
    sample_length_m: float | None = None,
    smoothing_m: float = 6e-6,
    window_m: float = 10e-6,
    min_jump_fraction: float = 0.1,
    quiet_fraction: float = 0.1,
    min_separation_m: float = 30e-6,
    hugoniot_window_m: float = 30e-6,
    min_track_frames: int = 2,
    rear_margin_m: float = 20e-6,
    min_fit_frames: int = 3,
    outlier_m: float = 20e-6,
) -> tuple[dict[str, np.ndarray], dict[str, float | int | bool | None]]:
    """(table, summary) of profiles σxx, vx of shape (nframes, nbins) on bin centres x_m."""
    frames = [
        find_steps(t, x_m, s, v, smoothing_m=smoothing_m, window_m=window_m)
        for t, s, v in zip(times_s, sigma_xx_pa, vx_m_s, strict=True)
    ]
    table = track_fronts(
        frames,
        min_jump_fraction=min_jump_fraction,
        quiet_fraction=quiet_fraction,
        min_separation_m=min_separation_m,
        hugoniot_window_m=hugoniot_window_m,
        min_track_frames=min_track_frames,
        x_max_m=np.inf if sample_length_m is None else sample_length_m - rear_margin_m,
    )
    summary = summarise_fronts(
        table,
        sample_length_m=sample_length_m,
        rear_margin_m=rear_margin_m,
        min_fit_frames=min_fit_frames,
        outlier_m=outlier_m,
    )
    return table, summary

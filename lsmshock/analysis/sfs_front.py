"""The front of the severely fractured state (SFS), tracked by its damage (docs/model.md §1, §9).

The source's deformation wave is the front of the SFS: behind it the sample is shattered,
ahead of it only the elastic precursor has passed, and under a short pulse it stops where
the rarefaction unloads it, which leaves the damaged region in front and the shielded one
behind. In the stress profiles of a porous lattice that front need not show as a step
(``analysis.fronts`` finds none after ~20 ns in the 9.3 % runs: the comminuted material
behind it carries little virial stress), but it shows in the damage. So here:

- D_k(x) is the mean damage of the sample particles whose *initial* x lies in bin x (width
  ``bin_m``) in frame k, smoothed by a centred running mean over ``smoothing_m`` (an odd
  number of bins; a void diameter, 50 µm, by default: a collapsed void is one step of the
  front, not a spike ahead of it).
- The front x_s(t_k) is the rear edge of the last bin with D_k ≥ ``level`` that is
  reached from the impact face without crossing ``gap_m`` or more of bins below the
  level (0 when there is none): a dip shorter than the gap (a pocket of grains that held,
  a thin, less damaged layer at the face itself) is part of the damaged region, while a
  patch of damage further ahead (a void collapsing on its own) joins the front only when
  the bins between fill in.
- The front has stopped at frame k when it never again gets more than ``stall_m`` past
  x_s(t_k): the stop time t_v is the first such frame's time, the stop position x_v =
  x_s(t_v). It reached the rear instead when x_s ≥ L − ``rear_margin_m`` in some frame.
  A front that moved in the last frame has not stopped (None).
- Its speed D: the least-squares slope of x_s over the frames from the first with x_s > 0
  up to t_v (at least two frames), m/s.

All positions are initial x from the impact face (m), like the shielded boundary of
``analysis.voids``, with which x_v is compared (docs/model.md §9: "boundary at 800 ns where it
vanished").
"""

from __future__ import annotations

import numpy as np


def smooth(profile: np.ndarray, bins: int) -> np.ndarray:
    """Centred running mean over ``bins`` (odd) bins; NaN bins (empty) are left out, and
    the ends average what they have."""
    d = np.asarray(profile, dtype=np.float64)
    ok = np.isfinite(d)
    k = np.ones(max(1, bins | 1))
    num = np.convolve(np.where(ok, d, 0.0), k, "same")
    den = np.convolve(ok.astype(np.float64), k, "same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, np.nan)


def front_position(
    smoothed: np.ndarray, edges: np.ndarray, level: float, gap_bins: int = 1
) -> float:
    """Rear edge (m) of the last bin with ``smoothed`` ≥ ``level`` reached from the first
    bin without crossing ``gap_bins`` or more consecutive bins below the level; edges
    (nbins + 1,) the bin edges in initial x. ``edges[0]`` when there is none."""
    above = np.flatnonzero(np.asarray(smoothed) >= level)  # NaN counts as below
    if not len(above) or above[0] >= gap_bins:
        return float(edges[0])
    jumps = np.flatnonzero(np.diff(above) - 1 >= gap_bins)
    last = above[jumps[0]] if len(jumps) else above[-1]
    return float(edges[last + 1])


def track(
    times_s: np.ndarray,
    fronts_m: np.ndarray,
    *,
    sample_length_m: float,
    stall_m: float,
    rear_margin_m: float,
) -> dict[str, float | int | bool | None]:
    """The stop, the speed and the last position of a front track (module docstring)."""
    t = np.asarray(times_s, dtype=np.float64)
    x = np.asarray(fronts_m, dtype=np.float64)
    out: dict[str, float | int | bool | None] = {
        "sfs_final_x0_m": float(x[-1]) if len(x) else None,
        "sfs_max_x0_m": float(x.max()) if len(x) else None,
        "sfs_stop_time_s": None,
        "sfs_stop_x0_m": None,
        "sfs_speed_m_s": None,
        "sfs_reached_rear": bool(len(x) and x.max() >= sample_length_m - rear_margin_m),
    }
    moving = np.flatnonzero(x > 0)
    if not len(moving) or out["sfs_reached_rear"]:
        return out
    ahead = np.maximum.accumulate(x[::-1])[::-1]  # the furthest the front gets from k on
    stalled = np.flatnonzero(ahead - x <= stall_m)
    stop = int(stalled[np.searchsorted(stalled, moving[0])]) if len(stalled) else len(x)
    if stop < len(x) - 1:  # it must have stayed put for a frame at least
        out["sfs_stop_time_s"], out["sfs_stop_x0_m"] = float(t[stop]), float(x[stop])
    fit = np.arange(moving[0], min(stop, len(x) - 1) + 1)
    if len(fit) >= 2:
        out["sfs_speed_m_s"] = float(np.polyfit(t[fit], x[fit], 1)[0])
    return out


def analyze_sfs(
    times_s: np.ndarray,
    damage_profiles: np.ndarray,
    edges: np.ndarray,
    *,
    level: float,
    smoothing_m: float,
    gap_m: float,
    stall_m: float,
    sample_length_m: float,
    rear_margin_m: float = 20e-6,
) -> tuple[dict[str, np.ndarray], dict[str, float | int | bool | None]]:
    """(table, summary) from damage profiles (nframes, nbins) on ``edges`` (initial x, m)."""
    bin_m = float(edges[1] - edges[0])
    bins = max(1, round(smoothing_m / bin_m))
    gap = max(1, round(gap_m / bin_m))
    x = np.array(
        [front_position(smooth(d, bins), edges, level, gap) for d in np.atleast_2d(damage_profiles)]
    )
    table = {"time_s": np.asarray(times_s, dtype=np.float64), "sfs_front_x0_m": x}
    summary = track(
        times_s,
        x,
        sample_length_m=sample_length_m,
        stall_m=stall_m,
        rear_margin_m=rear_margin_m,
    )
    return table, summary

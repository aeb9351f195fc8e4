"""Virtual gauges and the rear free surface (docs/model.md §8: what VISAR and embedded
gauges record).

- A gauge is Lagrangian, like an embedded manganin gauge: its members are the SAMPLE
  particles (region 0) whose INITIAL x lies within ``half_width_m`` of the gauge position
  x_g (|x0 − x_g| <= half width), over the whole width. They stay the same particles while
  the gauge moves with the material, so the record is σ(t) at a material point.
- A reading is the plain mean over the members: current x (m), σxx and σyy (Pa, tension
  positive: a shock reads σxx < 0), and vx (m/s). Particles all have the same area A, so
  the particle mean is also the area-weighted mean of the virial stress.
- The rear surface is the sample's rearmost column: sample particles with x0 within l/2
  of the largest sample x0. On the triangular lattice with rows along x, alternate rows
  end half a spacing apart, so l/2 takes the last particle of every row. Its mean vx is
  the free-surface velocity a VISAR records.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

SAMPLE = 0
GAUGE_COLUMNS = ("time_s", "gauge_x0_m", "x_m", "sigma_xx_pa", "sigma_yy_pa", "vx_m_s")


@dataclass(frozen=True)
class GaugeReadings:
    """Per-gauge means (each (n_gauges,)) at one time."""

    x_m: np.ndarray
    sigma_xx_pa: np.ndarray
    sigma_yy_pa: np.ndarray
    vx_m_s: np.ndarray


def _sample_x0(x0: np.ndarray, region: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x0 = np.asarray(x0, dtype=np.float64)
    region = np.asarray(region)
    if x0.ndim != 2 or x0.shape[1] != 2 or region.shape != (len(x0),):
        raise ValueError(f"x0 {x0.shape} must be (n, 2) and region {region.shape} (n,)")
    idx = np.flatnonzero(region == SAMPLE)
    if len(idx) == 0:
        raise ValueError("region holds no sample particle (region 0)")
    return idx, x0[idx, 0]


def gauge_members(
    x0: np.ndarray,
    region: np.ndarray,
    gauges_x_m: Sequence[float],
    half_width_m: float,
) -> list[np.ndarray]:
    """Per gauge, the sorted indices of sample particles with |x0 − x_g| <= half_width_m.

    Raises ValueError naming the gauge position when a gauge holds no particle.
    """
    if half_width_m <= 0:
        raise ValueError(f"half_width_m must be positive, not {half_width_m}")
    idx, xs = _sample_x0(x0, region)
    order = np.argsort(xs, kind="stable")
    xs_sorted, idx_sorted = xs[order], idx[order]
    gx = np.asarray(gauges_x_m, dtype=np.float64).reshape(-1)
    lo = np.searchsorted(xs_sorted, gx - half_width_m, side="left")
    hi = np.searchsorted(xs_sorted, gx + half_width_m, side="right")
    members = []
    for g, a, b in zip(gx, lo, hi, strict=True):
        if b <= a:
            raise ValueError(
                f"gauge at x0 = {g:.6g} m holds no sample particle within "
                f"{half_width_m:.3g} m (sample x0 spans {xs_sorted[0]:.6g} to "
                f"{xs_sorted[-1]:.6g} m)"
            )
        members.append(np.sort(idx_sorted[a:b]))
    return members


def gauge_readings(
    members: Sequence[np.ndarray],
    position: np.ndarray,
    stress: np.ndarray,
    velocity: np.ndarray,
) -> GaugeReadings:
    """Mean current x, σxx, σyy and vx over each gauge's members (see module docstring)."""
    if len(members) == 0:
        empty = np.zeros(0)
        return GaugeReadings(empty, empty, empty, empty)
    lengths = np.array([len(m) for m in members])
    if np.any(lengths == 0):
        raise ValueError(f"gauge {int(np.argmin(lengths))} has no member")
    flat = np.concatenate([np.asarray(m, dtype=np.int64) for m in members])
    label = np.repeat(np.arange(len(members)), lengths)

    def mean(v: np.ndarray) -> np.ndarray:
        return np.bincount(label, np.asarray(v, dtype=np.float64)[flat]) / lengths

    position, stress, velocity = (np.asarray(a) for a in (position, stress, velocity))
    return GaugeReadings(
        x_m=mean(position[:, 0]),
        sigma_xx_pa=mean(stress[:, 0]),
        sigma_yy_pa=mean(stress[:, 1]),
        vx_m_s=mean(velocity[:, 0]),
    )


def rear_surface(x0: np.ndarray, region: np.ndarray, spacing_m: float) -> np.ndarray:
    """Sorted indices of the sample's rearmost column: x0 >= max sample x0 − l/2."""
    if spacing_m <= 0:
        raise ValueError(f"spacing_m must be positive, not {spacing_m}")
    idx, xs = _sample_x0(x0, region)
    # a relative slack so that a row ending exactly l/2 short is in despite rounding
    return idx[xs >= xs.max() - 0.5 * spacing_m * (1 + 1e-6)]


def rear_velocity(members: np.ndarray, velocity: np.ndarray) -> float:
    """Mean vx (m/s) of the rear-surface particles: the free-surface velocity."""
    members = np.asarray(members, dtype=np.int64)
    if len(members) == 0:
        raise ValueError("the rear surface has no particle")
    return float(np.mean(np.asarray(velocity, dtype=np.float64)[members, 0]))


def gauge_rows(
    time_s: float, gauges_x_m: Sequence[float], readings: GaugeReadings
) -> list[dict[str, float]]:
    """Long-format rows (one per gauge) with the columns of GAUGE_COLUMNS."""
    gx = np.asarray(gauges_x_m, dtype=np.float64).reshape(-1)
    if len(gx) != len(readings.x_m):
        raise ValueError(f"{len(gx)} gauge positions but {len(readings.x_m)} readings")
    return [
        {
            "time_s": float(time_s),
            "gauge_x0_m": float(gx[k]),
            "x_m": float(readings.x_m[k]),
            "sigma_xx_pa": float(readings.sigma_xx_pa[k]),
            "sigma_yy_pa": float(readings.sigma_yy_pa[k]),
            "vx_m_s": float(readings.vx_m_s[k]),
        }
        for k in range(len(gx))
    ]

"""What every figure shares: display units, the "no data" note, saving and closing.

Display units (data stay SI until drawn): lengths in mm (µm for windows under 0.5 mm),
stresses in GPa, times in ns. A shock is σxx < 0 (tension positive, docs/model.md §8), so the
stress panels show −σ, compression upwards, and say so on the axis.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

MM = 1e3  # m -> mm
UM = 1e6  # m -> µm
GPA = 1e-9  # Pa -> GPa
NS = 1e9  # s -> ns


def save(fig: Figure, path: str | os.PathLike, dpi: int = 150) -> Path:
    """Write the figure to path atomically (temp name in the same folder, then os.replace),
    in the format its suffix names, and close it. Returns the path."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".") or "png")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
        close(fig)
    return path


def close(fig: Figure) -> None:
    """Release a figure's memory (pyplot keeps a reference otherwise)."""
    plt.close(fig)


def note(ax: Axes, text: str) -> None:
    """Grey centred text on an axes that has nothing (or not everything) to show."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color="0.45")


def has_rows(df, *columns: str) -> bool:
    """df is a non-empty table holding all the named columns."""
    return df is not None and len(df) > 0 and all(c in df.columns for c in columns)


def column(df, name: str) -> np.ndarray:
    """A column as float64; all-NaN when the table lacks it (or is None)."""
    if df is None:
        return np.zeros(0)
    if name not in df.columns:
        return np.full(len(df), np.nan)
    return np.asarray(df[name], dtype=np.float64)


def number(d: dict | None, key: str) -> float | None:
    """d[key] as a finite float, or None where d, the key or a finite value is missing."""
    v = None if d is None else d.get(key)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if np.isfinite(v) else None


def ns_label(t_s: float) -> str:
    """A time as 't = 130 ns' (two significant figures below 10 ns)."""
    t = t_s * NS
    return f"t = {t:.0f} ns" if abs(t) >= 10 else f"t = {t:.2g} ns"


def length_unit(span_m: float) -> tuple[str, float]:
    """('mm', 1e3) for spans from 0.5 mm up, ('µm', 1e6) below."""
    return ("mm", MM) if span_m >= 0.5e-3 else ("µm", UM)


def sequence_colours(n: int, cmap: str = "viridis") -> list:
    """n colours along a sequential map (early times / near gauges dark, late ones light)."""
    return list(plt.get_cmap(cmap)(np.linspace(0.0, 0.85, max(n, 1))))[:n]


def robust_limits(
    values, q: tuple[float, float] = (1.0, 99.0), pad: float = 0.1, spike: float = 0.5
) -> tuple[float, float, int]:
    """(lo, hi, n_outside): axis limits that a few outliers (a debris bin at −670 m/s
    beside a 0-150 m/s signal) do not set. The core is the q-th percentiles of the finite
    values and zero; a side whose extreme lies more than ``spike`` x the core's span
    beyond it is cut at the core plus ``pad`` of the span, otherwise it reaches the
    extreme (plus the pad). n_outside counts the values left outside."""
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    if not v.size:
        return -1.0, 1.0, 0
    a, b = np.percentile(v, q)
    a, b = min(a, 0.0), max(b, 0.0)
    span = (b - a) or max(abs(a), abs(b), 1.0)
    lo = a - pad * span if v.min() < a - spike * span else min(v.min(), a) - pad * span
    hi = b + pad * span if v.max() > b + spike * span else max(v.max(), b) + pad * span
    return float(lo), float(hi), int(np.count_nonzero((v < lo) | (v > hi)))


def clip_note(ax: Axes, values, lo: float, hi: float, unit: str) -> None:
    """Set ylim (lo, hi) and, when values lie outside it, say so in the axes' corner
    (how many, and the extreme values in ``unit``)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    ax.set_ylim(lo, hi)
    out = v[(v < lo) | (v > hi)]
    if out.size:
        ax.text(
            0.995,
            0.03,
            f"{out.size} outlier point(s) clipped (range {v.min():.4g} to {v.max():.4g} {unit})",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=7,
            color="0.35",
        )


def run_title(fig: Figure, run: str | None) -> None:
    """Put the run's name at the top of a figure (before any existing suptitle)."""
    if not run:
        return
    old = fig.get_suptitle()
    fig.suptitle(f"{run}: {old}" if old else run, fontsize=10, x=0.01, ha="left")

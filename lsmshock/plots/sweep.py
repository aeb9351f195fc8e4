"""The figure of a sweep's aggregate (``lsmshock sweep --analyze``, aggregate.csv): each
main figure against the first swept key, the mean over the seeds with their standard
deviation as error bars and their min-max range as a thin line; one line per
combination of the other swept keys. The shielded length against porosity is the
source's Fig. 12, with the spread over samples the source could not show.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from lsmshock.plots.base import GPA, MM, note

PANELS = (  # figure column, axis label, factor from SI to the plotted unit
    ("shielded_length_m", "shielded length (mm)", MM),
    ("shield_ratio", "shield ratio", 1.0),
    ("mean_damage", "mean damage", 1.0),
    ("n_collapsed", "collapsed voids", 1.0),
    ("waves.precursor_speed_m_s", "precursor speed (m/s)", 1.0),
    ("waves.hel_pa", "HEL (GPa)", GPA),
    ("waves.deformation_speed_m_s", "deformation wave speed (m/s)", 1.0),
    ("broken_bonds", "broken bonds", 1.0),
)


def _stat(df: pd.DataFrame, col: str, stat: str) -> np.ndarray:
    name = f"{col}_{stat}"
    if name not in df.columns:
        return np.full(len(df), np.nan)
    return pd.to_numeric(df[name], errors="coerce").to_numpy(dtype=np.float64)


def aggregate_figure(
    agg: pd.DataFrame, x_key: str | None, group_keys: Sequence[str], seed_key: str = "seed"
) -> Figure:
    """The panels of PANELS against ``x_key`` (None: one position, "all")."""
    fig, axes = plt.subplots(2, 4, figsize=(17, 7.5), layout="constrained")
    agg = agg.reset_index(drop=True)
    if x_key is None:
        xs, ticks = np.zeros(len(agg)), ["all"]
    elif pd.api.types.is_numeric_dtype(agg[x_key]) and not pd.api.types.is_bool_dtype(agg[x_key]):
        xs, ticks = agg[x_key].to_numpy(dtype=np.float64), None
    else:
        cats = list(dict.fromkeys(agg[x_key].astype(str)))
        xs, ticks = agg[x_key].astype(str).map({c: i for i, c in enumerate(cats)}).to_numpy(), cats
    agg = agg.assign(_x=np.asarray(xs, dtype=np.float64))
    groups = list(agg.groupby(list(group_keys), sort=False)) if group_keys else [((), agg)]
    n = agg["n"] if "n" in agg else pd.Series([1])
    for ax, (col, ylabel, factor) in zip(axes.flat, PANELS, strict=True):
        ax.set_xlabel(x_key or "")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if ticks is not None:
            ax.set_xticks(range(len(ticks)), ticks, rotation=20)
        if not np.isfinite(_stat(agg, col, "mean")).any():
            note(ax, f"no {col} data")
            continue
        for key, rows in groups:
            rows = rows.sort_values("_x")
            key = key if isinstance(key, tuple) else (key,)
            name = ", ".join(f"{k}={v}" for k, v in zip(group_keys, key, strict=True))
            mean = _stat(rows, col, "mean") * factor
            std = np.nan_to_num(_stat(rows, col, "std") * factor)
            lo, hi = _stat(rows, col, "min") * factor, _stat(rows, col, "max") * factor
            bars = ax.errorbar(
                rows["_x"], mean, yerr=std, fmt="o-", ms=5, capsize=4, label=name or None
            )
            ax.vlines(rows["_x"], lo, hi, colors=bars.lines[0].get_color(), lw=5, alpha=0.2)
    if group_keys:
        axes.flat[0].legend(fontsize=8)
    fig.suptitle(
        f"mean ± std over {seed_key} (n = {int(n.min())}-{int(n.max())} a point; shaded: min-max)",
        fontsize=10,
    )
    return fig

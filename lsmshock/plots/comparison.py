"""Figures that compare runs (docs/model.md §8): shielded length, shield ratio and mean
damage against a swept key (`lsmshock analyze` of several runs, sweeps), the collapse
ratio of several runs (the source's Fig. 12), and the speed-accuracy trade
(scripts/studies/tradeoff.py).

Each takes tables (pandas DataFrames, SI columns) and returns a Figure; the caller saves
it (`plots.save`). Missing data draws an empty panel with a note and never raises.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from lsmshock.plots.analysis import X_LABEL
from lsmshock.plots.base import MM, column, has_rows, note, sequence_colours

_METRICS = (
    ("shielded_length_m", "shielded length (mm)", MM),
    ("shield_ratio", "shield ratio (shielded / sample length)", 1.0),
    ("mean_damage", "mean damage", 1.0),
)


def comparison_figure(table, axis_key: str, group_keys: Sequence[str] | None = None) -> Figure:
    """Shielded length (mm), shield ratio and mean damage against the swept config key,
    one line per combination of the other varying keys (group_keys; by default every
    other column that takes more than one value but is not unique per row)."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), layout="constrained")
    for ax, (_, label, _) in zip(axes, _METRICS, strict=True):
        ax.set_xlabel(axis_key)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if not has_rows(table, axis_key):
        for ax in axes:
            note(ax, "no runs to compare")
        return fig
    table = table.reset_index(drop=True)
    xs = table[axis_key]
    numeric = np.issubdtype(np.asarray(xs).dtype, np.number)
    if not numeric:
        cats = list(dict.fromkeys(xs.astype(str)))
        xs = xs.astype(str).map({c: i for i, c in enumerate(cats)})
        for ax in axes:
            ax.set_xticks(range(len(cats)), cats, rotation=20)
    table = table.assign(_x=np.asarray(xs, dtype=np.float64))
    if group_keys is None:
        skip = {axis_key, "_x", *(m for m, _, _ in _METRICS)}
        group_keys = [
            c
            for c in table.columns
            if c not in skip and 1 < table[c].nunique(dropna=False) < len(table)
        ]
    groups = table.groupby(list(group_keys), dropna=False) if group_keys else [((), table)]
    for key, rows in groups:
        rows = rows.sort_values("_x")
        key = key if isinstance(key, tuple) else (key,)
        label = ", ".join(f"{k}={v}" for k, v in zip(group_keys, key, strict=True)) or "runs"
        for ax, (col, _, factor) in zip(axes, _METRICS, strict=True):
            ax.plot(rows["_x"], column(rows, col) * factor, "o-", ms=5, label=label)
    for ax, (col, _, _) in zip(axes, _METRICS, strict=True):
        if not np.isfinite(column(table, col)).any():
            note(ax, f"no {col} data")
    if group_keys:
        axes[0].legend(fontsize=8)
    return fig


def collapse_comparison_figure(runs: Sequence[tuple[str, object]]) -> Figure:
    """r_collapse against x for several runs (the source's Fig. 12): runs = [(label,
    collapse table), ...], one line per run through the segment centres that hold voids."""
    fig, ax = plt.subplots(figsize=(10, 4.2), layout="constrained")
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel("void collapse ratio r_collapse")
    ax.set_ylim(-0.03, 1.05)
    ax.grid(alpha=0.3)
    drawn = 0
    for (label, table), colour in zip(runs, sequence_colours(len(runs)), strict=True):
        if not has_rows(table, "segment_start_m", "segment_end_m", "r_collapse"):
            continue
        mid = 0.5 * (column(table, "segment_start_m") + column(table, "segment_end_m"))
        r = column(table, "r_collapse")
        ok = np.isfinite(r)
        if ok.any():
            ax.plot(mid[ok] * MM, r[ok], "o-", color=colour, ms=4, label=label)
            drawn += 1
    if drawn:
        ax.legend(fontsize=8)
    else:
        note(ax, "no run has voids")
    return fig


def tradeoff_figure(table, metrics: Sequence[str]) -> Figure:
    """Relative error against the reference (log) over cost relative to it (wall time,
    log, the same range in every panel), one panel per metric, one labelled point per
    variant (scripts/studies/tradeoff.py). A variant with no difference at all is drawn hollow on
    the panel's floor (a third of its smallest error); a panel whose reference has no
    value says so."""
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), layout="constrained")
    axes = axes.ravel()
    cost_all = column(table, "cost_vs_reference") if has_rows(table, "cost_vs_reference") else []
    finite = np.asarray(cost_all, dtype=float)
    finite = finite[np.isfinite(finite) & (finite > 0)]
    xlim = (finite.min() / 1.5, finite.max() * 1.5) if len(finite) else None
    for ax, key in zip(axes, metrics, strict=False):
        ax.set_title(key, fontsize=10)
        ax.set_xlabel("wall time / reference")
        ax.set_ylabel("relative error")
        ax.set_xscale("log")
        if xlim:
            ax.set_xlim(*xlim)
        ax.grid(alpha=0.3, which="both")
        if not has_rows(table, "cost_vs_reference", f"err_{key}"):
            note(ax, "no data")
            continue
        cost, err = column(table, "cost_vs_reference"), column(table, f"err_{key}")
        names = np.asarray(table["variant"])
        ok = np.isfinite(cost) & np.isfinite(err)
        pos, zero = ok & (err > 0), ok & (err == 0) & (names != "reference")
        if not pos.any():
            note(ax, "the reference has no value" if not ok.any() else "no differences")
            continue
        ax.set_yscale("log")
        floor = err[pos].min() / 3
        ax.scatter(cost[pos], err[pos], color="C0", zorder=3)
        ax.scatter(cost[zero], np.full(zero.sum(), floor), facecolors="none", edgecolors="C0")
        for c, e, name in zip(
            cost[pos | zero], np.where(pos, err, floor)[pos | zero], names[pos | zero], strict=True
        ):
            ax.annotate(str(name), (c, e), fontsize=7, xytext=(3, 3), textcoords="offset points")
        if zero.any():
            ax.axhline(floor, color="0.6", lw=0.6, ls=":")
            ax.annotate(
                "no difference",
                (0.01, floor),
                xycoords=("axes fraction", "data"),
                fontsize=7,
                color="0.45",
                va="bottom",
            )
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    return fig

"""Line figures of `lsmshock analyze` (docs/model.md §8): wave profiles, the x–t diagram of the
fronts, void collapse per segment, crack counts, fragment sizes and gauges (the figures that
compare runs are `plots.comparison`'s).

Each takes the tables the analysis writes (pandas DataFrames, SI columns) and returns a
Figure; the caller saves it (`plots.save`). Missing data — an empty table, an absent or
all-NaN column, no boundary — draws an empty panel with a note and never raises. The image
figures (damage maps, fragments, relative velocity) live in `plots.maps` and are
re-exported here.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from lsmshock.plots.base import (
    GPA,
    MM,
    NS,
    clip_note,
    column,
    has_rows,
    note,
    ns_label,
    number,
    robust_limits,
    sequence_colours,
)
from lsmshock.plots.maps import (  # noqa: F401 (re-exported: one place for the analysis figures)
    damage_maps_figure,
    fragments_removed_figure,
    particle_map_figure,
    relative_velocity_figure,
)

X_LABEL = "x (mm, from the impact face)"
_PROFILE_PANELS = (  # column, axis label, factor from SI to the plotted quantity
    ("sigma_xx_pa", "−σxx (GPa, compression +)", -GPA),
    ("sigma_yy_pa", "−σyy (GPa, compression +)", -GPA),
    ("vx_m_s", "vx (m/s)", 1.0),
    ("damage", "damage (broken / initial bonds)", 1.0),
)


def _zero(ax) -> None:
    ax.axhline(0.0, color="0.8", lw=0.6, zorder=0, label="_zero")


def profiles_figure(
    profiles,
    times_s: Sequence[float],
    *,
    sample_length_m: float | None = None,
    trap_x_m: tuple[float, float] | None = None,
) -> Figure:
    """−σxx, −σyy (GPa), vx (m/s) and damage, y-averaged, against x (mm): one line per
    requested time, drawn from the nearest stored frame (its time is the label, and a
    note says when the asked times were snapped to other frame times), as in the
    source's wave-profile figures (Yu & He 2017, Figs. 9a, 11c). The vx axis has robust
    limits (1st-99th percentile, widened): a debris spike would hide the signal, so
    clipped points are counted in its corner. The sample's rear face (x = L) and the
    trap behind it are marked at their initial positions."""
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8.5, 9.5), layout="constrained")
    for ax, (_, label, _) in zip(axes, _PROFILE_PANELS, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(X_LABEL)
    times = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
    frames = np.unique(column(profiles, "time_s")) if has_rows(profiles, "time_s", "x_m") else []
    frames = np.asarray(frames)[np.isfinite(frames)]
    if len(frames) == 0 or len(times) == 0:
        for ax in axes:
            note(ax, "no profiles" if len(frames) == 0 else "no times requested")
        return fig
    for ax in axes[:3]:
        _zero(ax)
    _regions(axes, sample_length_m, trap_x_m)
    t_all = column(profiles, "time_s")
    drawn, vx = [], []
    for t, colour in zip(times, sequence_colours(len(times)), strict=True):
        f = frames[np.nanargmin(np.abs(frames - t))] if np.isfinite(t) else frames[0]
        drawn.append(f)
        rows = profiles[t_all == f].sort_values("x_m")
        x = column(rows, "x_m") * MM
        vx.append(column(rows, "vx_m_s"))
        for ax, (col, _, factor) in zip(axes, _PROFILE_PANELS, strict=True):
            ax.plot(x, column(rows, col) * factor, color=colour, lw=1.2, label=ns_label(f))
    for ax, (col, _, _) in zip(axes, _PROFILE_PANELS, strict=True):
        if not np.isfinite(column(profiles, col)).any():
            note(ax, f"no {col} data")
    v = np.concatenate(vx)
    if np.isfinite(v).any():
        clip_note(axes[2], v, *robust_limits(v)[:2], "m/s")
    axes[0].legend(fontsize=8, ncols=min(len(times), 4), loc="best")
    snapped = [
        (t, f) for t, f in zip(times, drawn, strict=True) if abs(f - t) > 1e-3 * max(abs(t), 1e-12)
    ]
    if snapped:
        pairs = ", ".join(f"{t * NS:.4g} → {f * NS:.4g}" for t, f in snapped)
        axes[0].set_title(
            f"asked times snapped to the nearest stored frames (ns): {pairs}",
            fontsize=8,
            color="0.35",
            loc="left",
        )
    return fig


def _regions(axes, sample_length_m: float | None, trap_x_m) -> None:
    """The sample's rear face and the trap (initial x) on every panel."""
    has_trap = trap_x_m is not None and trap_x_m[1] > trap_x_m[0]
    if sample_length_m:
        label = "sample | trap (initial x)" if has_trap else "sample rear face (initial x)"
        for i, ax in enumerate(axes):
            ax.axvline(
                sample_length_m * MM, color="0.3", ls=":", lw=1, label=label if i == 0 else "_"
            )
    if has_trap:
        for i, ax in enumerate(axes):
            ax.axvspan(
                trap_x_m[0] * MM,
                trap_x_m[1] * MM,
                color="0.5",
                alpha=0.12,
                lw=0,
                label="trap" if i == 0 else "_",
            )


def fronts_figure(fronts, waves: dict | None) -> Figure:
    """Left: x–t diagram of the elastic precursor and the deformation wave (measured points,
    fitted lines x = x0 + c t with their speeds, the point where the deformation wave
    vanishes), and the front of the severely fractured state found in the damage
    (``analysis.sfs_front``, where it stops). Right: the amplitudes behind them (HEL,
    Hugoniot stress, peak, GPa) and the Hugoniot particle velocity (m/s, twin axis,
    drawn only when a deformation wave was found)."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.8), layout="constrained")
    ax.set_xlabel("front position x (mm)")
    ax.set_ylabel("time t (ns)")
    ax.grid(alpha=0.3)
    t = column(fronts, "time_s")
    drawn = False
    for key, name, colour, wave in (
        ("precursor_x_m", "elastic precursor", "C0", "precursor"),
        ("deformation_x_m", "deformation wave", "C3", "deformation"),
    ):
        x = column(fronts, key)
        ok = np.isfinite(x) & np.isfinite(t)
        if not ok.any():
            continue
        drawn = True
        ax.plot(x[ok] * MM, t[ok] * NS, "o", ms=3.5, color=colour, label=name)
        c = number(waves, f"{wave}_speed_m_s")
        if c is None:
            continue
        x0 = number(waves, f"{wave}_intercept_m")
        x0 = float(np.mean(x[ok] - c * t[ok])) if x0 is None else x0  # best intercept
        t_end = number(waves, "deformation_vanish_time_s") if wave == "deformation" else None
        tt = np.array([t[ok].min(), t_end if t_end is not None else t[ok].max()])
        ax.plot((x0 + c * tt) * MM, tt * NS, "-", color=colour, lw=1, label=f"fit {c:.0f} m/s")
    xs = column(fronts, "sfs_front_x0_m")
    ok = np.isfinite(xs) & np.isfinite(t)
    if ok.any() and (xs[ok] > 0).any():
        drawn = True
        c = number(waves, "sfs_speed_m_s")
        label = "SFS front (damage, initial x)" + (f", {c:.0f} m/s" if c is not None else "")
        ax.plot(xs[ok] * MM, t[ok] * NS, "-", color="C1", lw=1.5, label=label)
        ts, xs_stop = number(waves, "sfs_stop_time_s"), number(waves, "sfs_stop_x0_m")
        if ts is not None and xs_stop is not None:
            label = f"SFS front stops\n({xs_stop * MM:.2f} mm, {ts * NS:.0f} ns)"
            ax.plot(xs_stop * MM, ts * NS, "D", ms=8, color="C1", mec="k", label=label)
    tv, xv = number(waves, "deformation_vanish_time_s"), number(waves, "deformation_vanish_x_m")
    if tv is not None and xv is not None:
        drawn = True
        label = f"deformation wave vanishes\n({xv * MM:.2f} mm, {tv * NS:.0f} ns)"
        ax.plot(xv * MM, tv * NS, "*", ms=13, color="k", label=label)
    if drawn:
        ax.legend(fontsize=8, loc="upper left")
    else:
        note(ax, "no fronts found")
    ax2.set_xlabel("time t (ns)")
    ax2.set_ylabel("|σxx| behind the front (GPa, compressive)")
    ax2.grid(alpha=0.3)
    handles = []
    for key, name, style in (
        ("precursor_stress_pa", "precursor (HEL)", "C0o-"),
        ("hugoniot_stress_pa", "Hugoniot stress", "C3s-"),
        ("peak_stress_pa", "peak stress", "C7^:"),
    ):
        s = column(fronts, key)
        if np.isfinite(s).any():
            handles += ax2.plot(t * NS, np.abs(s) * GPA, style, ms=3, lw=1, label=name)
    u = column(fronts, "hugoniot_vx_m_s")
    if np.isfinite(u).any():  # the twin axis only when there is a deformation wave
        ax3 = ax2.twinx()
        ax3.set_ylabel("Hugoniot particle velocity vx (m/s)")
        handles += ax3.plot(t * NS, u, "C2d--", ms=3, lw=1, label="Hugoniot vx (right)")
    if handles:
        ax2.legend(handles=handles, fontsize=8, loc="best")
    else:
        note(ax2, "no amplitudes")
    return fig


def collapse_figure(collapse, boundary_x_m: float | None, sample_length_m: float) -> Figure:
    """Void-collapse ratio r_collapse = collapsed / voids per x-segment (bars; × where a
    segment holds no void), mean damage per segment (twin axis), and the shielded region
    from the boundary to the rear face (shaded, with its length and the shield ratio)."""
    fig, ax = plt.subplots(figsize=(10, 4.2), layout="constrained")
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel("void collapse ratio r_collapse")
    ax.set_ylim(0, 1.08)
    ax2 = ax.twinx()
    ax2.set_ylabel("mean damage per segment", color="C3")
    L = float(sample_length_m) if sample_length_m else None
    if has_rows(collapse, "segment_start_m", "segment_end_m"):
        a, b = column(collapse, "segment_start_m"), column(collapse, "segment_end_m")
        r, mid = column(collapse, "r_collapse"), 0.5 * (a + b)
        ok = np.isfinite(r)
        if ok.any():
            ax.bar(
                a[ok] * MM,
                r[ok],
                width=(b - a)[ok] * MM,
                align="edge",
                color="C0",
                alpha=0.75,
                edgecolor="white",
                label="r_collapse",
            )
        else:
            note(ax, "no voids in any segment")
        if (~ok).any():
            ax.plot(
                mid[~ok] * MM,
                np.zeros((~ok).sum()),
                "x",
                color="0.4",
                clip_on=False,
                label="no voids",
            )
        d = column(collapse, "mean_damage")
        if np.isfinite(d).any():
            ax2.plot(mid * MM, d, "o-", color="C3", ms=3.5, lw=1, label="mean damage (right)")
            ax2.set_ylim(bottom=0)
    else:
        note(ax, "no collapse data")
    if boundary_x_m is not None and np.isfinite(boundary_x_m) and L:
        ls = L - boundary_x_m
        ax.axvspan(
            boundary_x_m * MM,
            L * MM,
            color="0.5",
            alpha=0.18,
            label=f"shielded: {ls * MM:.2f} mm, ratio {ls / L:.2f}",
        )
    else:
        ax.set_title("no shielded region found", fontsize=10, color="0.35")
    if L:
        ax.set_xlim(0, L * MM)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    if h1 or h2:
        ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper right", framealpha=0.9)
    return fig


_CRACK_LABELS = {
    "broken_bonds": "all broken bonds",
    "transgranular": "transgranular (grain bonds)",
    "intergranular": "intergranular (grain-boundary bonds)",
}


def cracks_figure(cracks) -> Figure:
    """Broken bonds against time (all, transgranular, intergranular) and the number of
    fragments (connected pieces of intact bonds) against time."""
    fig, (ax, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), layout="constrained")
    ax.set_ylabel("broken bonds")
    ax2.set_ylabel("fragments")
    ax2.set_xlabel("time t (ns)")
    t = column(cracks, "time_s") * NS
    for a, series in (
        (ax, ("broken_bonds", "transgranular", "intergranular")),
        (ax2, ("n_fragments",)),
    ):
        a.grid(alpha=0.3)
        drawn = False
        for key, style in zip(series, ("k-", "C0--", "C3-."), strict=False):
            v = column(cracks, key)
            if np.isfinite(v).any():
                drawn = True
                a.plot(t, v, style, lw=1.3, label=_CRACK_LABELS.get(key, key))
        if drawn and len(series) > 1:
            a.legend(fontsize=8)
        elif not drawn:
            note(a, "no crack data")
    return fig


def fragment_sizes_figure(sizes) -> Figure:
    """Fragment-size distribution, log-log: dN/ds, fragments per unit size in logarithmic
    bins, against size s in particles (a fragment's area is s × particle area (√3/2) l²);
    a power law N(s) ∝ s^−β reads as a straight line."""
    fig, ax = plt.subplots(figsize=(6.5, 4.5), layout="constrained")
    ax.set_xlabel("fragment size (particles)")
    ax.set_ylabel("fragments per unit size, dN/ds (1/particle)")
    s = np.asarray(sizes if sizes is not None else [], dtype=np.float64).ravel()
    s = s[np.isfinite(s) & (s >= 1)]
    if s.size == 0:
        note(ax, "no fragments")
        return fig
    edges = np.unique(np.floor(np.logspace(0, np.log10(s.max() + 1), 30)))
    edges = np.append(edges[edges <= s.max()], s.max() + 1)
    counts, _ = np.histogram(s, edges)
    centre = np.sqrt(edges[:-1] * (edges[1:] - 1))  # geometric mean of the sizes in a bin
    keep = counts > 0  # dN/ds: a bin holds edges[k+1] - edges[k] integer sizes
    ax.plot(
        centre[keep], (counts / np.diff(edges))[keep], "o-", color="C0", ms=4, lw=1, label="dN/ds"
    )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.set_title(f"{s.size:,} fragments, largest {int(s.max()):,} particles", fontsize=10)
    return fig


def gauges_figure(gauges, rear_time_s=None, rear_velocity=None) -> Figure:
    """Histories at the virtual gauges (one line per gauge, labelled by its initial x):
    −σxx, −σyy (GPa) and vx (m/s) against t (ns), and the rear free-surface velocity
    (what a VISAR records)."""
    fig, axes = plt.subplots(2, 2, sharex=True, figsize=(11, 7), layout="constrained")
    panels = (*_PROFILE_PANELS[:3], (None, "rear free-surface velocity (m/s)", 1.0))
    for ax, (_, label, _) in zip(axes.flat, panels, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time t (ns)")
    if has_rows(gauges, "time_s", "gauge_x0_m"):
        g_all = column(gauges, "gauge_x0_m")
        ids = np.unique(g_all[np.isfinite(g_all)])
        for g, colour in zip(ids, sequence_colours(len(ids), "plasma"), strict=True):
            rows = gauges[g_all == g].sort_values("time_s")
            t = column(rows, "time_s") * NS
            for ax, (col, _, factor) in zip(axes.flat[:3], panels[:3], strict=True):
                ax.plot(
                    t, column(rows, col) * factor, color=colour, lw=1, label=f"x0 = {g * MM:.2f} mm"
                )
        axes.flat[0].legend(fontsize=7, ncols=2)
        for ax, (col, _, _) in zip(axes.flat[:3], panels[:3], strict=True):
            if not np.isfinite(column(gauges, col)).any():
                note(ax, f"no {col} data")
    else:
        for ax in axes.flat[:3]:
            note(ax, "no gauges")
    tr = np.asarray(rear_time_s if rear_time_s is not None else [], dtype=np.float64)
    vr = np.asarray(rear_velocity if rear_velocity is not None else [], dtype=np.float64)
    if tr.size and tr.shape == vr.shape and np.isfinite(vr).any():
        axes[1, 1].plot(tr * NS, vr, "k-", lw=1.2, label="rear face")
    else:
        note(axes[1, 1], "no rear-velocity record")
    return fig

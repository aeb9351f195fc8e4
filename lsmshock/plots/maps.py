"""Image figures of `lsmshock analyze` (docs/model.md §8): per-particle maps (damage, τ_max,
fragments), damage maps at several times, fragments-removed views, relative velocity.

A map is not a scatter: the particles (up to ~760 000) are binned onto square pixels of
about 1.5 lattice spacings — the spacing estimated from the particle density, l ≈
√(area / (n √3/2)), unless pixel_m is given — so a dense region fills every pixel and an
empty pixel (white) is a void, a crack or a removed fragment. A pixel shows the mean of
its particles (`analysis.grid.bin_mean_2d`), or, for labels (categorical=True), the label
of one of them, since the mean of two labels means nothing. y is folded into [0, W) (the
sample is periodic in y); the aspect is equal; lengths in mm (µm below 0.5 mm).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from lsmshock.analysis.grid import bin_index, bin_mean_2d
from lsmshock.plots.base import length_unit, note, ns_label

FIG_WIDTH_IN = 11.0
MAX_PIXELS_X = 4000
MAX_ARROWS = 2500
N_LABEL_COLOURS = 20  # tab20; label k gets colour (7 k) mod 20, so neighbours differ in hue


def _x_range(xs: Sequence[np.ndarray], extent_x, width_m: float) -> tuple[float, float]:
    if extent_x is not None:
        return float(extent_x[0]), float(extent_x[1])
    finite = [v[np.isfinite(v)] for v in xs]
    finite = [v for v in finite if v.size]
    if not finite:
        return 0.0, float(width_m)
    lo, hi = min(v.min() for v in finite), max(v.max() for v in finite)
    return (float(lo), float(hi)) if hi > lo else (float(lo), float(lo + width_m))


def _pixel(x: np.ndarray, x_range, width_m: float, pixel_m: float | None) -> float:
    span = x_range[1] - x_range[0]
    if pixel_m is None:
        n = max(int(np.count_nonzero((x >= x_range[0]) & (x <= x_range[1]))), 1)
        pixel_m = 1.5 * np.sqrt(span * width_m / (n * np.sqrt(3) / 2))
    return float(max(pixel_m, span / MAX_PIXELS_X))


def _raster(x, y, values, width_m, x_range, pixel_m, categorical=False) -> np.ndarray:
    """(ny, nx) image of the particles' values; NaN where a pixel holds none."""
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.mod(np.asarray(y, dtype=np.float64).ravel(), width_m)
    v = np.asarray(values, dtype=np.float64).ravel()
    nx = max(int(round((x_range[1] - x_range[0]) / pixel_m)), 1)
    ny = max(int(round(width_m / pixel_m)), 1)
    xe, ye = np.linspace(*x_range, nx + 1), np.linspace(0.0, width_m, ny + 1)
    if x.size == 0:
        return np.full((ny, nx), np.nan)
    if not categorical:
        return bin_mean_2d(x, y, v, xe, ye)[0]
    img = np.full(ny * nx, np.nan)
    kx, ky = bin_index(x, xe), bin_index(y, ye)
    ok = (kx >= 0) & (ky >= 0) & np.isfinite(v) & (v >= 0)
    img[ky[ok] * nx + kx[ok]] = (v[ok].astype(np.int64) * 7) % N_LABEL_COLOURS  # one of them
    return img.reshape(ny, nx)


def _panel_height(x_range, width_m: float) -> float:
    return float(np.clip(FIG_WIDTH_IN * width_m / (x_range[1] - x_range[0]), 0.6, 6.0))


def _draw(ax, img, x_range, width_m, cmap, vmin, vmax, categorical=False):
    unit, f = length_unit(max(x_range[1] - x_range[0], width_m))
    if categorical:
        cmap, vmin, vmax = "tab20", -0.5, N_LABEL_COLOURS - 0.5
    cm = plt.get_cmap(cmap).with_extremes(bad="white")
    extent = (x_range[0] * f, x_range[1] * f, 0.0, width_m * f)
    im = ax.imshow(
        np.ma.masked_invalid(img),
        origin="lower",
        extent=extent,
        cmap=cm,
        vmin=vmin,
        vmax=vmax,
        interpolation="nearest",
        aspect="equal",
    )
    ax.set_ylabel(f"y ({unit})")
    ax.set_xlabel(f"x ({unit}, from the impact face)")
    return im


def particle_map_figure(
    x,
    y,
    values,
    width_m: float,
    label: str,
    cmap: str = "viridis",
    vmin=None,
    vmax=None,
    title: str | None = None,
    extent_x=None,
    *,
    pixel_m: float | None = None,
    categorical: bool = False,
) -> Figure:
    """One per-particle quantity (damage, τ_max, a fragment label, ...) as an image of the
    sample, x along the shock, with a colour bar labelled `label` (not for labels)."""
    x = np.asarray(x, dtype=np.float64).ravel()
    xr = _x_range([x], extent_x, width_m)
    fig, ax = plt.subplots(
        figsize=(FIG_WIDTH_IN, _panel_height(xr, width_m) + 1.6), layout="constrained"
    )
    img = _raster(x, y, values, width_m, xr, _pixel(x, xr, width_m, pixel_m), categorical)
    im = _draw(ax, img, xr, width_m, cmap, vmin, vmax, categorical)
    if not np.isfinite(img).any():
        note(ax, "no particles to show")
    if not categorical:
        wide = xr[1] - xr[0] >= 2 * width_m  # a strip: a bar below fits it, one beside does not
        loc = dict(location="bottom", shrink=0.4, aspect=40) if wide else dict(shrink=0.9)
        fig.colorbar(im, ax=ax, label=label, **loc)
    ax.set_title(title if title is not None else label, fontsize=10)
    return fig


def damage_maps_figure(
    frames: Sequence[tuple],
    width_m: float,
    extent_x=None,
    *,
    pixel_m: float | None = None,
    cmap: str = "viridis",
) -> Figure:
    """Damage maps at several times, frames = [(time_s, x, y, damage), ...], stacked top to
    bottom on the same x range and pixels, one shared colour bar from 0 to 1."""
    frames = list(frames or [])
    xs = [np.asarray(f[1], dtype=np.float64).ravel() for f in frames]
    xr = _x_range(xs, extent_x, width_m)
    pixel = _pixel(xs[0], xr, width_m, pixel_m) if xs and xs[0].size else None
    n = max(len(frames), 1)
    fig, axes = plt.subplots(
        n,
        1,
        sharex=True,
        sharey=True,
        squeeze=False,
        layout="constrained",
        figsize=(FIG_WIDTH_IN, n * _panel_height(xr, width_m) + 1.4),
    )
    axes = axes[:, 0]
    if not frames:
        note(axes[0], "no frames")
    for ax, (t, _, y, d), xi in zip(axes, frames, xs, strict=False):
        px = pixel if pixel is not None else _pixel(xi, xr, width_m, pixel_m)
        img = _raster(xi, y, d, width_m, xr, px)
        _draw(ax, img, xr, width_m, cmap, 0.0, 1.0)
        d = np.asarray(d, dtype=np.float64)
        mean = f", mean damage {np.nanmean(d):.3f}" if np.isfinite(d).any() else ""
        ax.set_title(ns_label(t) + mean, fontsize=9, loc="left")
        if not np.isfinite(img).any():
            note(ax, "no particles to show")
    for ax in axes[:-1]:
        ax.set_xlabel("")
    sm = ScalarMappable(norm=Normalize(0.0, 1.0), cmap=cmap)
    fig.colorbar(sm, ax=list(axes), label="damage (broken / initial bonds)", shrink=0.9)
    return fig


def fragments_removed_figure(
    x, y, keep, labels, width_m: float, extent_x=None, *, pixel_m: float | None = None
) -> Figure:
    """Top: the sample coloured by fragment (connected piece of intact bonds). Bottom: only
    the particles kept (keep mask, e.g. those in large fragments), so the removed
    fragments leave white and show the crack network."""
    x = np.asarray(x, dtype=np.float64).ravel()
    y, labels = np.asarray(y).ravel(), np.asarray(labels).ravel()
    keep = np.ones(x.size, bool) if keep is None else np.asarray(keep, bool).ravel()
    xr = _x_range([x], extent_x, width_m)
    px = _pixel(x, xr, width_m, pixel_m)
    fig, axes = plt.subplots(
        2,
        1,
        sharex=True,
        sharey=True,
        layout="constrained",
        figsize=(FIG_WIDTH_IN, 2 * _panel_height(xr, width_m) + 1.4),
    )
    n_frag = np.unique(labels[labels >= 0]).size if labels.size else 0
    removed = int(np.count_nonzero(~keep))
    share = removed / x.size if x.size else 0.0
    for ax, m, title in (
        (axes[0], np.ones(x.size, bool), f"{n_frag:,} fragments (colour = fragment)"),
        (axes[1], keep, f"fragments removed: {removed:,} particles ({share:.1%}) left out"),
    ):
        img = _raster(x[m], y[m], labels[m], width_m, xr, px, categorical=True)
        _draw(ax, img, xr, width_m, None, None, None, categorical=True)
        ax.set_title(title, fontsize=9, loc="left")
        if not np.isfinite(img).any():
            note(ax, "no particles to show")
    axes[0].set_xlabel("")
    return fig


def _nice(v: float) -> float:
    """1, 2 or 5 × a power of ten, at most v."""
    p = 10.0 ** np.floor(np.log10(v))
    return float(max(m for m in (1.0, 2.0, 5.0) if m * p <= v * (1 + 1e-12)) * p)


def spin_limits(omega) -> tuple[float, float]:
    """(−s, s): a colour range symmetric about 0 for a map of ω (rad/s), s the largest
    |ω| of its finite cells (1 when there is none, or all are 0)."""
    w = np.abs(np.asarray(omega, dtype=np.float64))
    w = w[np.isfinite(w)]
    s = float(w.max()) if w.size and w.max() > 0 else 1.0
    return -s, s


def relative_velocity_figure(
    X,
    Y,
    U,
    V,
    background=None,
    extent=None,
    *,
    background_label: str = "",
    background_cmap: str = "Greys",
    background_extent=None,
    background_limits: tuple[float, float] | None = None,
    title: str | None = None,
) -> Figure:
    """Relative velocity v − ⟨v⟩ (arrows, m/s, with a reference arrow) over a window, on an
    optional background image (ny, nx) with its colour bar; slipping and rotating shatters
    show as shear bands and vortices (at most MAX_ARROWS arrows).

    ``extent`` = (x0, x1, y0, y1) m: the axes' range (and the image's, unless
    ``background_extent`` gives the image its own, e.g. the cells' edges, which may reach
    past the window). ``background_limits``: the colour range (vmin, vmax), else the
    image's. The rotational law's spin map is such a background: cell-mean ω in rad/s on
    a diverging map symmetric about 0 (``spin_limits``)."""
    X, Y, U, V = (np.asarray(a, dtype=np.float64).ravel() for a in (X, Y, U, V))
    ok = np.isfinite(X) & np.isfinite(Y) & np.isfinite(U) & np.isfinite(V)
    if extent is None:
        extent = (X[ok].min(), X[ok].max(), Y[ok].min(), Y[ok].max()) if ok.any() else (0, 1, 0, 1)
    x0, x1, y0, y1 = (float(e) for e in extent)
    unit, f = length_unit(max(x1 - x0, y1 - y0))
    w = 6.5 if background is not None else 7.5  # inches of plot, a colour bar beside it
    h = float(np.clip(w * (y1 - y0) / max(x1 - x0, 1e-30), 2.0, 9.0))
    fig, ax = plt.subplots(figsize=(8.5, h + 1.2), layout="constrained")
    if background is not None:
        bx0, bx1, by0, by1 = (
            (x0, x1, y0, y1) if background_extent is None else map(float, background_extent)
        )
        lo, hi = (None, None) if background_limits is None else background_limits
        im = ax.imshow(
            np.ma.masked_invalid(np.asarray(background, dtype=np.float64)),
            origin="lower",
            extent=(bx0 * f, bx1 * f, by0 * f, by1 * f),
            cmap=plt.get_cmap(background_cmap).with_extremes(bad="white"),
            interpolation="nearest",
            vmin=lo,
            vmax=hi,
        )
        fig.colorbar(im, ax=ax, label=background_label, shrink=0.9)
    idx = np.flatnonzero(ok)[:: max(1, int(np.ceil(ok.sum() / MAX_ARROWS)))]
    speed = np.hypot(U[idx], V[idx])
    if idx.size and speed.max() > 0:
        q = ax.quiver(
            X[idx] * f,
            Y[idx] * f,
            U[idx],
            V[idx],
            color="tab:red",
            angles="xy",
            pivot="mid",
            width=0.0025,
        )
        ref = _nice(float(np.percentile(speed, 90)) or float(speed.max()))
        ax.quiverkey(q, 0.85, 1.02, ref, f"{ref:g} m/s", labelpos="E", coordinates="axes")
    else:
        note(ax, "no relative velocity to show")
    ax.set_xlim(x0 * f, x1 * f)
    ax.set_ylim(y0 * f, y1 * f)
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({unit}, from the impact face)")
    ax.set_ylabel(f"y ({unit})")
    ax.set_title(title or "relative velocity v − ⟨v⟩ (m/s)", fontsize=10, loc="left")
    return fig

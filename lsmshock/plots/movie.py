"""The shock movie of ``lsmshock analyze --movie``: one movie frame per stored frame.

Each frame shows, top to bottom on one x axis (mm, current positions, fixed over the run):

- the damage map (broken / initial bonds per particle, 0 to 1: a colour scale that is
  fixed by definition, the same in every frame and every run) of every particle of the
  scene (impactor, sample, trap), binned onto pixels as the other maps (``plots.maps``);
  white is empty space: voids, cracks, gaps;
- the y-averaged compressive stress −σxx (GPa, compression up) and
- the y-averaged particle velocity vx (m/s), both with limits fixed over the run (robust
  percentiles, so a debris spike does not squash the signal);
- vertical lines at the fronts of that frame: the elastic precursor, the deformation wave
  (when one is found), the front of the severely fractured state (SFS, found in initial x
  and drawn where that material is now), and the sample's rear face (the trap behind it);
- the time in ns in the map's corner, the run's name in the title.

Damage rather than σxx for the map: the stress is in the profiles below it, and the
damage map shows what the profiles cannot, where the sample breaks and voids close.

Written with matplotlib's animation writers: H.264 MP4 (``FFMpegWriter``) when ffmpeg is
on PATH, else an animated GIF (``PillowWriter``). Frames come from an iterator, one at a
time: only the movie frames (fixed size, about 0.7 MB each as GIF palette images) are
held, never the particles of more than one frame.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import animation

from lsmshock.plots.base import GPA, MM, NS
from lsmshock.plots.maps import _pixel, _raster

FPS = 8
DPI = 100
WIDTH_IN = 8.0
MAX_PIXELS_X = 800  # map pixels along x: about one per screen pixel
FRONTS = (  # key of MovieFrame.fronts, legend label, line style
    ("precursor", "elastic precursor", dict(color="C0", ls="--")),
    ("deformation", "deformation wave", dict(color="C3", ls="-.")),
    ("sfs", "SFS front (damage)", dict(color="m", ls="-")),
    ("rear", "sample rear face", dict(color="0.3", ls=":")),  # "sample | trap" with a trap
)


@dataclass
class MovieFrame:
    """One stored frame as the movie draws it (SI units; NaN where a front is absent)."""

    time_s: float
    x: np.ndarray  # (n,) current particle x (m)
    y: np.ndarray  # (n,) current particle y (m)
    damage: np.ndarray  # (n,) broken / initial bonds
    profile_x_m: np.ndarray  # bin centres of the y-averaged profile (m)
    sigma_xx_pa: np.ndarray  # area-averaged σxx per bin (Pa, tension positive)
    vx_m_s: np.ndarray  # mean vx per bin (m/s)
    fronts: dict[str, float]  # FRONTS key -> current x (m)


@dataclass(frozen=True)
class MovieLayout:
    """What is fixed over the run: title, x range (m), width (m), the profile limits."""

    title: str
    x_range_m: tuple[float, float]
    width_m: float
    stress_gpa: tuple[float, float]  # −σxx axis limits (GPa)
    vx_m_s: tuple[float, float]  # vx axis limits (m/s)
    clipped: bool = False  # some profile values lie outside those limits
    trap: bool = False  # a trap lies behind the sample


def ffmpeg_available() -> bool:
    """matplotlib finds an ffmpeg executable (rcParams['animation.ffmpeg_path'])."""
    return animation.FFMpegWriter.isAvailable()


class _PaletteGIFWriter(animation.PillowWriter):
    """PillowWriter keeping each frame as a 256-colour palette image (what a GIF stores
    anyway) instead of RGBA: a quarter of the memory."""

    def grab_frame(self, **savefig_kwargs):
        super().grab_frame(**savefig_kwargs)
        frames = getattr(self, "_frames", None)
        if frames:
            from PIL import Image

            frames[-1] = frames[-1].convert("RGB").convert("P", palette=Image.Palette.ADAPTIVE)


def movie_writer(mp4: bool | None = None):
    """(writer, suffix): FFMpegWriter and '.mp4' when ffmpeg is there (or mp4=True), else
    PillowWriter and '.gif'."""
    if mp4 if mp4 is not None else ffmpeg_available():
        args = ["-pix_fmt", "yuv420p"]  # what players expect of H.264
        return animation.FFMpegWriter(fps=FPS, codec="h264", extra_args=args), ".mp4"
    return _PaletteGIFWriter(fps=FPS), ".gif"


def _map_height_in(layout: MovieLayout) -> float:
    span = layout.x_range_m[1] - layout.x_range_m[0]
    return float(np.clip(0.9 * WIDTH_IN * layout.width_m / span, 0.8, 3.6))


class _Scene:
    """The figure and the artists each frame updates."""

    def __init__(self, layout: MovieLayout, first: MovieFrame):
        hm = _map_height_in(layout)
        h = round((hm + 5.2) * DPI / 2) * 2 / DPI  # an even pixel height (H.264)
        self.fig = fig = plt.figure(figsize=(WIDTH_IN, h), dpi=DPI, layout="constrained")
        ax_map, ax_s, ax_v = fig.subplots(
            3, 1, sharex=True, gridspec_kw={"height_ratios": [hm, 2.0, 2.0]}
        )
        self.layout, xr = layout, layout.x_range_m
        self.pixel = max(_pixel(first.x, xr, layout.width_m, None), (xr[1] - xr[0]) / MAX_PIXELS_X)
        cmap = plt.get_cmap("viridis").with_extremes(bad="white")
        self.im = ax_map.imshow(
            np.ma.masked_invalid(self._image(first)),
            origin="lower",
            extent=(xr[0] * MM, xr[1] * MM, 0.0, layout.width_m * MM),
            cmap=cmap,
            vmin=0.0,
            vmax=1.0,
            interpolation="nearest",
            aspect="auto",
        )
        fig.colorbar(self.im, ax=ax_map, label="damage", pad=0.01, fraction=0.04)
        ax_map.set_ylabel("y (mm)")
        self.clock = ax_map.text(
            0.01,
            0.95,
            "",
            transform=ax_map.transAxes,
            ha="left",
            va="top",
            fontsize=11,
            bbox=dict(facecolor="white", alpha=0.8, edgecolor="none", pad=2),
        )
        ax_s.set_ylabel("−σxx (GPa, compression +)")
        ax_v.set_ylabel("vx (m/s)")
        ax_v.set_xlabel("x (mm, from the impact face; current positions)")
        ax_s.set_ylim(*layout.stress_gpa)
        ax_v.set_ylim(*layout.vx_m_s)
        for ax in (ax_s, ax_v):
            ax.grid(alpha=0.3)
            ax.axhline(0.0, color="0.8", lw=0.6, zorder=0)
        if layout.clipped:
            ax_v.text(
                0.995,
                0.03,
                "limits: 0.5-99.5 % of the run's values, outliers clipped",
                transform=ax_v.transAxes,
                ha="right",
                fontsize=7,
                color="0.35",
            )
        ax_v.set_xlim(xr[0] * MM, xr[1] * MM)
        (self.s_line,) = ax_s.plot([], [], "k-", lw=1.2)
        (self.v_line,) = ax_v.plot([], [], "C2-", lw=1.2)
        self.marks = {
            key: [ax.axvline(np.nan, lw=1.1, **style) for ax in (ax_map, ax_s, ax_v)]
            for key, _, style in FRONTS
        }
        handles = [self.marks[key][1] for key, _, _ in FRONTS]
        names = [name for _, name, _ in FRONTS]
        if layout.trap:
            names[-1] = "sample | trap"
        fig.legend(handles, names, loc="outside lower center", ncols=4)
        fig.suptitle(layout.title, fontsize=10)
        self.update(first)
        fig.canvas.draw()
        fig.set_layout_engine("none")  # freeze the layout: the frames then draw faster

    def _image(self, f: MovieFrame) -> np.ndarray:
        lay = self.layout
        return _raster(f.x, f.y, f.damage, lay.width_m, lay.x_range_m, self.pixel)

    def update(self, f: MovieFrame) -> None:
        self.im.set_data(np.ma.masked_invalid(self._image(f)))
        self.clock.set_text(f"t = {f.time_s * NS:.1f} ns")
        x = np.asarray(f.profile_x_m) * MM
        self.s_line.set_data(x, -np.asarray(f.sigma_xx_pa) * GPA)
        self.v_line.set_data(x, np.asarray(f.vx_m_s))
        for key, lines in self.marks.items():
            xf = f.fronts.get(key, np.nan)
            for ln in lines:
                ln.set_visible(bool(np.isfinite(xf)))
                if np.isfinite(xf):
                    ln.set_xdata([xf * MM, xf * MM])


def write_movie(
    frames: Iterable[MovieFrame], layout: MovieLayout, out: Path, mp4: bool | None = None
) -> tuple[Path, int]:
    """Draw the frames into ``out``/shock.mp4 (ffmpeg) or shock.gif, written under a
    temporary name and renamed when complete; returns (path, frames written)."""
    writer, suffix = movie_writer(mp4)
    out = Path(out)
    final = out / f"shock{suffix}"
    tmp = out / f".shock.partial{suffix}"
    it = iter(frames)
    first = next(it, None)
    if first is None:
        raise ValueError("no frames to draw")
    scene, n = _Scene(layout, first), 0
    try:
        with writer.saving(scene.fig, str(tmp), DPI):
            for frame in itertools.chain([first], it):
                scene.update(frame)
                writer.grab_frame()
                n += 1
        os.replace(tmp, final)
    finally:
        tmp.unlink(missing_ok=True)
        plt.close(scene.fig)
    return final, n

"""The figures of ``lsmshock analyze``: one PNG per view, drawn from an Analysis, each
titled with the run's name; and the movie (``draw_movie``, ``plots/movie.py``).

Each figure is drawn on its own; one that fails is reported and the others still come
(the numbers were written before any figure). Maps show the sample region at the map
frames (``analysis.map_times_s``), in current (Eulerian) positions.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from lsmshock.io.frames_h5 import iter_frames
from lsmshock.sample.lattice import REGION_TRAP
from lsmshock.workflows.analysis_pass import MapFrame, RunStatic
from lsmshock.workflows.analyze import Analysis

MOVIE_MIN_FRAMES = 10  # analyze draws the movie by default from this many frames up
MOVIE_FILES = ("shock.mp4", "shock.gif")


def draw_outputs(r: Analysis, path: Path, *, figures: bool, movie: bool | None, say) -> None:
    """The figures (``figures``) and the movie of the run at ``path`` into path/figures;
    ``movie`` None: with the figures, from MOVIE_MIN_FRAMES analysed frames up. What fails
    is reported through ``say``."""
    out, run = path / "figures", run_label(path, r)
    if movie is None:
        movie = figures and len(r.fronts) >= MOVIE_MIN_FRAMES
    if figures or movie:  # figures/ then shows this analysis only
        out.mkdir(exist_ok=True)
        for old in MOVIE_FILES:
            (out / old).unlink(missing_ok=True)
    if figures:
        for problem in draw_all(r, out, run):
            say(f"figure not drawn: {problem}")
        say(f"{out}: figures drawn")
    if movie:
        try:
            written, n = draw_movie(r, path, out, run)
        except Exception as exc:  # the numbers and figures are written already
            say(f"movie not written: {type(exc).__name__}: {exc}")
            return
        say(f"{written}: movie of {n} frames")


def run_label(path: Path, r: Analysis) -> str:
    """The run's name on its figures: the directory's, and the config's when it differs."""
    name, cfg_name = Path(path).resolve().name, r.static.cfg.name
    return name if not cfg_name or cfg_name == name else f"{name} ({cfg_name})"


def trap_extent(st: RunStatic) -> tuple[float, float] | None:
    """(start, end) initial x of the trap region behind the sample (m), None without one."""
    x = st.x0[st.region == REGION_TRAP, 0]
    return (st.length_m, float(x.max()) + st.spacing_m / 2) if x.size else None


def draw_all(r: Analysis, out: Path, run: str | None = None) -> list[str]:
    """Draw every figure into ``out``, each titled ``run``; returns the problems (figure
    name: error)."""
    from lsmshock import plots

    out.mkdir(exist_ok=True)
    for old in out.glob("*.png"):  # figures of an earlier analysis (other map times)
        old.unlink()
    st, a = r.static, r.static.cfg.analysis
    s = st.in_sample
    rear = (None, None)
    if r.series is not None and "rear_velocity_m_s" in r.series:
        rear = (r.series["time_s"].to_numpy(), r.series["rear_velocity_m_s"].to_numpy())
    views: dict[str, Callable] = {
        "profiles": lambda: plots.profiles_figure(
            r.profiles,
            list(a.profile_times_s),
            sample_length_m=st.length_m,
            trap_x_m=trap_extent(st),
        ),
        "fronts": lambda: plots.fronts_figure(r.fronts, r.waves),
        "collapse": lambda: plots.collapse_figure(
            r.collapse, r.summary.get("shield_boundary_x_m"), st.length_m
        ),
        "cracks": lambda: plots.cracks_figure(r.cracks),
        "fragment_sizes": lambda: plots.fragment_sizes_figure(r.fragment_sizes),
        "gauges": lambda: plots.gauges_figure(r.gauges, *rear),
        "damage_maps": lambda: plots.damage_maps_figure(
            [(m.time_s, m.x[s], m.y[s], m.damage[s]) for m in r.maps], st.width_m
        ),
    }
    if r.maps:
        last = r.maps[-1]
        views["fragments_removed"] = lambda: plots.fragments_removed_figure(
            last.x[s], last.y[s], last.keep[s], last.labels[s], st.width_m, _extent(last, st)
        )
    for m in r.maps:
        tag = f"{m.time_s * 1e9:.0f}ns"
        views[f"tau_max_{tag}"] = _tau_view(plots, m, st)
        views[f"relative_velocity_{tag}"] = _velocity_view(plots, m, st)
    problems = []
    for name, draw in views.items():
        try:
            fig = draw()
            plots.run_title(fig, run)
            plots.save(fig, out / f"{name}.png")
        except Exception as exc:  # a figure must not cost the user the other figures
            problems.append(f"{name}: {type(exc).__name__}: {exc}")
    return problems


def _extent(m: MapFrame, st: RunStatic) -> tuple[float, float]:
    """x range of a map: the sample as it stands in that frame, with a 2 l margin."""
    x = m.x[st.in_sample]
    return float(np.min(x)) - 2 * st.spacing_m, float(np.max(x)) + 2 * st.spacing_m


def _tau_view(plots, m: MapFrame, st: RunStatic) -> Callable:
    s = st.in_sample
    return lambda: plots.particle_map_figure(
        m.x[s],
        m.y[s],
        m.tau_max_pa[s] / 1e9,
        st.width_m,
        "max shear stress τ_max (GPa)",
        cmap="magma",
        title=f"t = {m.time_s * 1e9:.0f} ns",
        extent_x=_extent(m, st),
    )


def _velocity_view(plots, m: MapFrame, st: RunStatic) -> Callable:
    """The relative-velocity arrows; for a rotational-law run over the spin map, the
    particles' cell-mean ω (rad/s, red counter-clockwise, blue clockwise)."""
    X, Y, U, V = m.quiver
    title = f"velocity minus local mean, t = {m.time_s * 1e9:.0f} ns"
    if m.spin is None:
        return lambda: plots.relative_velocity_figure(
            X, Y, U, V, extent=m.quiver_window, title=title
        )
    from lsmshock.plots.maps import spin_limits

    omega, cells = m.spin
    return lambda: plots.relative_velocity_figure(
        X,
        Y,
        U,
        V,
        omega,
        m.quiver_window,
        background_label="particle spin ω, cell mean (rad/s)",
        background_cmap="RdBu_r",
        background_extent=cells,
        background_limits=spin_limits(omega),
        title=f"{title}, over the particles' spin",
    )


def draw_movie(r: Analysis, run_dir: Path, out: Path, run: str, mp4: bool | None = None):
    """figures/shock.mp4 or shock.gif (``plots/movie.py``), one movie frame per analysed
    frame (every stored frame unless analysis.end_time_s cuts them): a second pass over
    frames.h5 reading only positions and damage, one frame at a time, with each frame's
    profile and fronts from the analysis. Returns (path, frames written)."""
    from lsmshock.plots import base, movie

    st, prof, fr = r.static, r.profiles, r.fronts
    groups = [rows.sort_values("x_m") for _, rows in prof.groupby("time_s", sort=True)]
    x_bins = groups[0]["x_m"].to_numpy()
    dx = float(np.median(np.diff(x_bins))) if len(x_bins) > 1 else st.spacing_m
    s_lo, s_hi, _ = base.robust_limits(-prof["sigma_xx_pa"] * base.GPA, (0.5, 99.5), 0.1)
    v_lo, v_hi, n_out = base.robust_limits(prof["vx_m_s"], (0.5, 99.5), 0.1)
    layout = movie.MovieLayout(
        title=f"{run}: damage and y-averaged profiles",
        x_range_m=(float(x_bins[0] - dx / 2), float(x_bins[-1] + dx / 2)),
        width_m=st.width_m,
        stress_gpa=(s_lo, s_hi),
        vx_m_s=(v_lo, v_hi),
        clipped=n_out > 0,
        trap=trap_extent(st) is not None,
    )
    sfs = fr["sfs_front_x0_m"].to_numpy() if "sfs_front_x0_m" in fr else np.full(len(fr), np.nan)

    def frames():
        stored = iter_frames(run_dir / "frames.h5", ["position_m", "damage"])
        # the analysed frames first: zip then reads no frame past analysis.end_time_s
        for k, (rows, (_, t, f)) in enumerate(zip(groups, stored, strict=False)):
            x, ux = rows["x_m"].to_numpy(), rows["ux_m"].to_numpy()
            ok = np.isfinite(ux)

            def now(x0, x=x[ok], ux=ux[ok]):  # where the material that started at x0 is
                return x0 + np.interp(x0, x, ux) if np.isfinite(x0) and len(x) else np.nan

            pos = f["position_m"]
            yield movie.MovieFrame(
                time_s=t,
                x=pos[:, 0],
                y=pos[:, 1],
                damage=f["damage"],
                profile_x_m=x,
                sigma_xx_pa=rows["sigma_xx_pa"].to_numpy(),
                vx_m_s=rows["vx_m_s"].to_numpy(),
                fronts={
                    "precursor": float(fr["precursor_x_m"].iloc[k]),
                    "deformation": float(fr["deformation_x_m"].iloc[k]),
                    "sfs": now(sfs[k]) if sfs[k] > 0 else np.nan,
                    "rear": now(st.length_m),
                },
            )

    return movie.write_movie(frames(), layout, out, mp4)

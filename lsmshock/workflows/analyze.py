"""``lsmshock analyze RUN_DIR``: stream the frames of a run through the analyses of
docs/model.md §8 and write ``analysis/`` (CSV, JSON, OVITO export) and ``figures/`` (PNG).

Order: read the static description (sample, bond table, config); one pass over the frames,
one frame in memory at a time (``workflows/analysis_pass.py``: the full-size run stays far
below 4 GiB); then fronts and waves, void collapse per segment, the shielded region and the
summary (here); then the files; figures and the movie last (``workflows/analyze_figures.py``:
a figure that fails is reported, the numbers are already written).
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from lsmshock.analysis import damage as dmg
from lsmshock.analysis import fronts, sfs_front
from lsmshock.analysis import voids as vds
from lsmshock.config import Config
from lsmshock.io.outdir import atomic_path, write_json
from lsmshock.io.run_dir import run_config, run_series
from lsmshock.workflows.analysis_pass import (
    PROFILE_COLUMNS,
    MapFrame,
    RunStatic,
    check_against_sample,
    load_static,
    spin_fields,
    stream,
)


@dataclass
class Analysis:
    """Everything one run's analysis produced (tables as DataFrames)."""

    static: RunStatic
    profiles: pd.DataFrame
    fronts: pd.DataFrame
    waves: dict
    cracks: pd.DataFrame
    voids: pd.DataFrame
    collapse: pd.DataFrame
    collapse_history: pd.DataFrame
    gauges: pd.DataFrame
    damage_grid: pd.DataFrame
    fragment_sizes: np.ndarray
    summary: dict
    maps: list[MapFrame]
    series: pd.DataFrame | None


def _front_options(cfg: Config) -> dict:
    a = cfg.analysis
    return {
        "smoothing_m": a.front_smoothing_m,
        "window_m": a.front_window_m,
        "min_jump_fraction": a.front_min_jump_fraction,
        "hugoniot_window_m": a.hugoniot_window_m,
    }


def _shield(st: RunStatic, collapse: dict, seg_damage: np.ndarray, edges: np.ndarray) -> dict:
    """The shielded region from the collapse ratio, or from the damage when the sample
    has fewer than ``analysis.min_voids_for_collapse`` voids (docs/model.md §8)."""
    a, L = st.cfg.analysis, st.length_m
    n_voids = int(np.sum(collapse["n_voids"]))
    b_c, len_c = vds.shielded_from_collapse(collapse, L, a.shield_collapse_level)
    b_d, len_d = vds.shielded_from_damage(seg_damage, edges, L, a.shield_damage_level)
    by_collapse = n_voids >= a.min_voids_for_collapse and np.isfinite(b_c)
    boundary, length = (b_c, len_c) if by_collapse else (b_d, len_d)
    return {
        "shield_method": "collapse" if by_collapse else "damage",
        "shield_boundary_x_m": _num(boundary),
        "shielded_length_m": _num(length),
        "shield_ratio": _num(length / L) if np.isfinite(length) else None,
        "shielded_length_collapse_m": _num(len_c),
        "shielded_length_damage_m": _num(len_d),
    }


def _initial_x(x_now: float | None, table: dict, col: dict) -> float | None:
    """The initial (Lagrangian) x of the material at current x ``x_now`` in the last frame
    that saw the deformation wave: x − mean displacement there (the shielded boundary and
    the segments are in initial x)."""
    if x_now is None:
        return None
    seen = np.flatnonzero(np.isfinite(np.asarray(table["deformation_x_m"], dtype=float)))
    if not len(seen):
        return None
    ux = np.asarray(col["ux"][seen[-1]])
    ok = np.isfinite(ux)
    return _num(x_now - np.interp(x_now, col["x_bins"][ok], ux[ok])) if ok.any() else None


def segment_edges(length: float, step: float) -> np.ndarray:
    """0, step, 2 step, ... and ``length``: segments of exactly ``step``, the last one
    shorter when ``length`` is not a multiple (within 1e-9 of one it is)."""
    n = max(1, int(np.ceil(length / step - 1e-9)))
    return np.minimum(step * np.arange(n + 1), length)


def _num(v) -> float | None:
    v = float(v)
    return v if np.isfinite(v) else None


def on_grid(v: float | None, step: float) -> float | None:
    """A value measured on a grid of spacing ``step``, rounded to the decimals that
    resolve the grid (a thousandth of a step): 0.0005, not 0.0004999999999999998."""
    if v is None or not np.isfinite(v):
        return None
    return round(float(v), max(0, 3 - int(np.floor(np.log10(step)))))


#: summary / waves keys measured on the segment grid (analysis.segment_m) and on the SFS
#: grid (analysis.sfs_bin_m)
SEGMENT_KEYS = (
    "shield_boundary_x_m",
    "shielded_length_m",
    "shielded_length_collapse_m",
    "shielded_length_damage_m",
    "collapse_rise_start_x_m",
    "collapse_rise_end_x_m",
    "shielded_length_rear_scan_m",
)
SFS_KEYS = ("sfs_final_x0_m", "sfs_max_x0_m", "sfs_stop_x0_m")


def analyze(path: Path, cfg: Config, say=lambda m: None, export=None) -> Analysis:
    """The numbers of one run (no files written)."""
    st = load_static(path, cfg)
    check_against_sample(cfg, st)
    a, L = cfg.analysis, st.length_m
    say(f"{path}: {len(st.region):,} particles, {len(st.sample.void_diameter_m)} voids")
    col = stream(path, st, say, export or (lambda *args: None))
    table, waves = fronts.analyze_fronts(
        np.array(col["t"]),
        col["x_bins"],
        np.array(col["sxx"]),
        np.array(col["vx"]),
        sample_length_m=L,
        **_front_options(cfg),
    )
    waves["deformation_vanish_x0_m"] = _initial_x(waves["deformation_vanish_x_m"], table, col)
    sfs_table, sfs = sfs_front.analyze_sfs(
        np.array(col["t"]),
        np.array(col["sfs_damage"]),
        col["sfs_edges"],
        level=a.sfs_damage_level,
        smoothing_m=a.sfs_smoothing_m,
        gap_m=a.sfs_gap_m,
        stall_m=a.sfs_stall_m,
        sample_length_m=L,
    )
    table["sfs_front_x0_m"] = sfs_table["sfs_front_x0_m"]
    waves.update(sfs)
    pos, damage, labels, sizes, centres, ratio, flags = col["final"]
    seg = segment_edges(L, a.segment_m)
    x0s = st.x0[:, 0]
    collapse = vds.collapse_by_segment(st.sample.void_center_m[:, 0], flags, seg)
    seg_damage = dmg.damage_by_segment(x0s, damage, seg, mask=st.in_sample)
    shield = _shield(st, collapse, seg_damage, seg)
    rise = vds.collapse_transition(collapse)
    shield["collapse_rise_start_x_m"] = _num(rise["rise_start_x_m"])
    shield["collapse_rise_end_x_m"] = _num(rise["rise_end_x_m"])
    shield["shielded_length_rear_scan_m"] = (
        (_num(L - rise["rise_start_x_m"]) if np.isfinite(rise["rise_start_x_m"]) else _num(L))
        if len(flags)
        else None
    )
    for key in SEGMENT_KEYS:
        shield[key] = on_grid(shield[key], a.segment_m)
    for key in SFS_KEYS:
        waves[key] = on_grid(waves[key], a.sfs_bin_m)
    boundary = shield["shield_boundary_x_m"]
    stop = waves["sfs_stop_x0_m"]
    shield["boundary_minus_sfs_stop_m"] = (
        None
        if boundary is None or stop is None
        else on_grid(boundary - stop, min(a.segment_m, a.sfs_bin_m))
    )
    dmg_in, dmg_sh = vds.region_damage(
        x0s, damage, np.nan if boundary is None else boundary, st.in_sample
    )
    summary = {
        "time_s": float(col["t"][-1]),
        "n_frames": len(col["t"]),
        **shield,
        "mean_damage": float(np.mean(damage[st.in_sample])),
        "damaged_region_mean_damage": _num(dmg_in),
        "shielded_region_mean_damage": _num(dmg_sh),
        "n_voids": int(len(flags)),
        "n_collapsed": int(np.sum(flags)),
        "porosity": st.sample.porosity,
        "sample_length_m": L,
        "width_m": st.width_m,
        **{k: col["cracks"][-1][k] for k in ("broken_bonds", "transgranular", "intergranular")},
        "n_fragments": col["cracks"][-1]["n_fragments"],
        "waves": waves,
    }
    gx_edges = segment_edges(L, a.damage_grid_m)
    gy_edges = segment_edges(st.width_m, a.damage_grid_m)
    grid = dmg.damage_grid(
        x0s[st.in_sample],
        st.x0[st.in_sample, 1],
        damage[st.in_sample],
        gx_edges,
        gy_edges,
        st.width_m,
    )
    gxc, gyc = np.meshgrid(
        0.5 * (gx_edges[1:] + gx_edges[:-1]), 0.5 * (gy_edges[1:] + gy_edges[:-1])
    )
    c0 = st.sample.void_center_m
    return Analysis(
        static=st,
        profiles=pd.concat(col["profiles"], ignore_index=True),
        fronts=pd.DataFrame(table),
        waves=waves,
        cracks=pd.DataFrame(col["cracks"]),
        voids=pd.DataFrame(
            {
                "void_id": np.arange(len(flags)),
                "x_m": c0[:, 0],
                "y_m": c0[:, 1],
                "diameter_m": st.sample.void_diameter_m,
                "x_now_m": centres[:, 0],
                "y_now_m": centres[:, 1],
                "free_area_ratio_initial": col["ratio0"],
                "free_area_ratio_final": ratio,
                "collapsed": flags.astype(bool),
            }
        ),
        collapse=pd.DataFrame({**collapse, "mean_damage": seg_damage}),
        collapse_history=pd.DataFrame(col["collapse_history"]),
        gauges=pd.DataFrame(col["gauges"]),
        damage_grid=pd.DataFrame(
            {"x0_m": gxc.ravel(), "y0_m": gyc.ravel(), "damage": grid.ravel()}
        ),
        fragment_sizes=sizes,
        summary=summary,
        maps=col["maps"],
        series=run_series(path),
    )


def analyze_run(
    path: Path,
    overrides: list[str] | None = None,
    *,
    figures: bool = True,
    movie: bool | None = None,
    say: Callable[[str], None] = lambda m: None,
) -> dict:
    """Analyse one run directory into ``analysis/`` and ``figures/``; returns the summary.

    ``movie``: write figures/shock.mp4 (or .gif without ffmpeg); None: with the figures
    when the run has at least ``analyze_figures.MOVIE_MIN_FRAMES`` (10) analysed frames."""
    from lsmshock.io.extxyz import ExtXYZWriter
    from lsmshock.io.run_dir import check_run_dir

    path = check_run_dir(path)
    cfg = run_config(path, overrides)
    out = path / "analysis"
    out.mkdir(exist_ok=True)
    with contextlib.ExitStack() as stack:
        export = None
        if cfg.analysis.ovito:
            tmp = stack.enter_context(atomic_path(out / "frames.extxyz"))
            names = OVITO_PROPERTIES + spin_fields(path)  # + θ, ω of a rotational run
            writer = stack.enter_context(ExtXYZWriter(tmp, names))
            export = _exporter(writer)
        result = analyze(path, cfg, say, export)
    _write_tables(result, out, cfg)
    say(f"{out}: tables written")
    from lsmshock.workflows.analyze_figures import draw_outputs

    draw_outputs(result, path, figures=figures, movie=movie, say=say)
    return result.summary


#: the export's particle columns; a rotational-law run adds its frames' SPIN fields
#: ``rotation_rad`` (rad) and ``angular_velocity_rad_s`` (rad/s), as stored in frames.h5
OVITO_PROPERTIES = ["region", "velocity", "stress", "damage", "tau_max", "grain", "fragment"]


def _exporter(writer):
    """Write a map frame to the extended-XYZ file (OVITO_PROPERTIES, and the spin fields
    of a rotational-law run, as particle columns)."""

    def export(mf: MapFrame, pos, vel, stress, st: RunStatic, spin=None) -> None:
        grain = st.sample.grain_id
        writer.write_frame(
            mf.time_s,
            pos,
            {
                "region": st.region,
                "velocity": vel,
                "stress": stress,
                "damage": mf.damage,
                "tau_max": mf.tau_max_pa,
                "grain": np.zeros(len(pos), np.int32) if grain is None else grain,
                "fragment": mf.labels,
                **(spin or {}),
            },
            (float(pos[:, 0].min()), float(pos[:, 0].max()) + st.spacing_m, 0.0, st.width_m),
        )

    return export


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, float_format="%.9g")


def _write_tables(r: Analysis, out: Path, cfg: Config) -> None:
    from lsmshock.config import config_to_toml
    from lsmshock.io.outdir import write_text

    _write_csv(r.profiles[PROFILE_COLUMNS], out / "profiles.csv")
    _write_csv(r.fronts, out / "fronts.csv")
    _write_csv(r.cracks, out / "cracks.csv")
    _write_csv(r.voids, out / "voids.csv")
    _write_csv(r.collapse, out / "collapse.csv")
    _write_csv(r.collapse_history, out / "collapse_history.csv")
    _write_csv(r.gauges, out / "gauges.csv")
    _write_csv(r.damage_grid, out / "damage_grid.csv")
    sizes, counts = np.unique(r.fragment_sizes, return_counts=True)
    _write_csv(pd.DataFrame({"size_particles": sizes, "count": counts}), out / "fragments.csv")
    write_json(out / "waves.json", r.waves)
    write_json(out / "summary.json", r.summary)
    write_text(out / "config.toml", config_to_toml(cfg))


def summary_if_fresh(path: Path, overrides: list[str] | None = None) -> dict | None:
    """analysis/summary.json when it is newer than frames.h5 and was made with the same
    [analysis] settings as ``overrides`` ask for now (``--reuse``), else None."""
    from lsmshock.config import config_to_toml, load_config

    a = Path(path) / "analysis"
    s, f, used = a / "summary.json", Path(path) / "frames.h5", a / "config.toml"
    if not (s.is_file() and f.is_file() and used.is_file()):
        return None
    if s.stat().st_mtime < f.stat().st_mtime:
        return None
    if config_to_toml(load_config(used)) != config_to_toml(run_config(Path(path), overrides)):
        return None
    return json.loads(s.read_text(encoding="utf-8"))


def compare_runs(summaries: list[tuple[Path, dict]], out: Path, figures: bool = True):
    """comparison.csv (+ comparison.png) of several analysed runs in ``out``."""
    import tomllib

    from lsmshock.analysis.compare import comparison_axis, comparison_table, flatten
    from lsmshock.config import config_to_toml, load_config

    runs = []
    for path, summary in summaries:
        # resolved, so a key added since an older run was made reads as its default
        cfg = tomllib.loads(config_to_toml(load_config(Path(path) / "config.toml")))
        cfg.pop("analysis", None)
        runs.append((str(path), flatten(cfg), summary))
    table = comparison_table(runs)
    axis = comparison_axis(table)
    out.mkdir(parents=True, exist_ok=True)
    _write_csv(table, out / "comparison.csv")
    if figures:
        from lsmshock import plots

        plots.save(plots.comparison_figure(table, axis), out / "comparison.png")
        collapses = [
            (_run_label(table, i, axis), pd.read_csv(Path(p) / "analysis" / "collapse.csv"))
            for i, (p, _) in enumerate(summaries)
        ]
        plots.save(plots.collapse_comparison_figure(collapses), out / "collapse_ratio.png")
    return table


def _run_label(table: pd.DataFrame, i: int, axis: str) -> str:
    """A run's legend label: the swept key's value (e.g. voids.porosity = 0.093)."""
    if axis != "run" and axis in table:
        return (
            f"{axis} = {table[axis].iloc[i]:g}"
            if isinstance(table[axis].iloc[i], float)
            else f"{axis} = {table[axis].iloc[i]}"
        )
    return str(table["run"].iloc[i])

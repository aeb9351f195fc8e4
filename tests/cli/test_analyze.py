"""``lsmshock analyze`` end to end on real (small) runs: the contract of analysis/ and
figures/, the physics the analysis must recover from the solver, and the CLI's errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.config import load_config
from lsmshock.io.extxyz import read_extxyz
from lsmshock.io.outdir import prepare_dir
from lsmshock.workflows.run import run_directory
from lsmshock.workflows.sample_dir import write_sample_dir

ROOT = Path(__file__).resolve().parents[2]
RHO, E, G = 5000.0, 250e9, 104e9
NU = E / (2 * G) - 1
C_L = math.sqrt(E / (1 - NU * NU) / RHO)  # plane stress: (λ + 2μ) = E / (1 − ν²)

# A dense single crystal under a 100 m/s piston: one elastic front at c_L carrying
# σxx = −ρ c_L v_p (docs/model.md §6, §9); narrow (12 rows) so it runs in a second or two.
PISTON = [
    "lattice.length_m=300e-6",
    "lattice.width_m=10e-6",
    "run.duration_s=35e-9",
    "output.frame_interval_s=5e-9",
    "analysis.profile_times_s=[10e-9, 20e-9, 30e-9]",
    "analysis.segment_m=50e-6",
]
# The small porous polycrystal under a flyer, briefly.
FLYER = [
    "run.duration_s=30e-9",
    "output.frame_interval_s=10e-9",
    "analysis.segment_m=25e-6",
    "analysis.map_times_s=[10e-9, 30e-9]",
]


def _run(out: Path, config: str, sets: list[str]) -> Path:
    cfg = load_config(ROOT / "configs" / config, sets)
    prepare_dir(out, overwrite=False)
    write_sample_dir(cfg, out, plot=False)
    assert run_directory(cfg, out, resume=False, threads=None).status == "completed"
    return out


@pytest.fixture(scope="module")
def piston_run(tmp_path_factory):
    out = _run(tmp_path_factory.mktemp("piston") / "run", "dense_piston.toml", PISTON)
    res = CliRunner().invoke(app, ["analyze", str(out), "--no-figures"])
    assert res.exit_code == 0, res.output
    return out


@pytest.fixture(scope="module")
def flyer_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("flyer")
    runs = [
        _run(base / f"p{p}", "small.toml", [*FLYER, f"voids.porosity={p}"]) for p in (0.05, 0.093)
    ]
    res = CliRunner().invoke(
        app, ["analyze", *map(str, runs), "--out", str(base / "cmp")], catch_exceptions=False
    )
    assert res.exit_code == 0, res.output
    return runs, base / "cmp"


def test_elastic_piston_front_speed_and_stress(piston_run):
    """The analysis recovers c_L and ρ c_L v_p from the solver's frames (a detector that
    picked the ringing or a bin edge would miss by more than the tolerance)."""
    waves = json.loads((piston_run / "analysis" / "waves.json").read_text())
    assert waves["precursor_speed_m_s"] == pytest.approx(C_L, rel=0.01)
    assert waves["hel_pa"] == pytest.approx(RHO * C_L * 100.0, rel=0.01)
    assert waves["deformation_speed_m_s"] is None  # an elastic run has one wave
    summary = json.loads((piston_run / "analysis" / "summary.json").read_text())
    assert summary["broken_bonds"] == 0 and summary["mean_damage"] == 0
    assert summary["n_voids"] == 0 and summary["shield_method"] == "damage"
    assert summary["shielded_length_m"] == pytest.approx(300e-6)  # nothing damaged


def test_elastic_piston_profiles_and_gauges(piston_run):
    prof = pd.read_csv(piston_run / "analysis" / "profiles.csv")
    cols = ["time_s", "x_m", "sigma_xx_pa", "sigma_yy_pa", "vx_m_s", "damage", "ux_m"]
    assert list(prof.columns) == cols
    last = prof[prof.time_s == prof.time_s.max()]
    behind = last[(last.x_m > 20e-6) & (last.x_m < C_L * last.time_s - 40e-6)]
    assert behind.vx_m_s.median() == pytest.approx(100.0, rel=0.02)  # u_p = v_p
    g = pd.read_csv(piston_run / "analysis" / "gauges.csv")
    assert set(g.columns) >= {"time_s", "gauge_x0_m", "x_m", "sigma_xx_pa", "vx_m_s"}
    first = g[g.gauge_x0_m == g.gauge_x0_m.min()]  # at L/4 = 75 µm: reached at ~10 ns
    before, after = first[first.time_s < 9e-9], first[first.time_s > 20e-9]
    assert (before.sigma_xx_pa == 0).all() and (before.vx_m_s == 0).all()
    assert after.vx_m_s.to_numpy() == pytest.approx(100.0, rel=0.03)
    # the macroscopic stress at the gauge: σxx = −ρ c_L v_p (a particle mean of the
    # reference-area virial would read (1 − ε) of it, 1.4 % low)
    assert after.sigma_xx_pa.to_numpy() == pytest.approx(-RHO * C_L * 100.0, rel=0.01)


@pytest.mark.slow
def test_analysis_directory_contract(flyer_runs):
    runs, _ = flyer_runs
    a = runs[1] / "analysis"
    for name, cols in {
        "collapse.csv": [
            "segment_start_m",
            "segment_end_m",
            "n_voids",
            "n_collapsed",
            "r_collapse",
        ],
        "voids.csv": [
            "x_m",
            "y_m",
            "free_area_ratio_initial",
            "free_area_ratio_final",
            "collapsed",
        ],
        "fronts.csv": ["time_s", "precursor_x_m", "deformation_x_m", "sfs_front_x0_m"],
        "cracks.csv": ["time_s", "broken_bonds", "transgranular", "intergranular", "n_fragments"],
    }.items():
        assert set(cols) <= set(pd.read_csv(a / name).columns), name
    summary = json.loads((a / "summary.json").read_text())
    for k in (
        "shielded_length_m",
        "shield_ratio",
        "mean_damage",
        "damaged_region_mean_damage",
        "shielded_region_mean_damage",
        "n_voids",
        "n_collapsed",
        "boundary_minus_sfs_stop_m",
    ):
        assert k in summary
    waves = json.loads((a / "waves.json").read_text())
    for k in (
        "precursor_speed_m_s",
        "deformation_speed_m_s",
        "hel_pa",
        "hugoniot_stress_pa",
        "deformation_vanish_time_s",
        "deformation_vanish_x_m",
        "sfs_stop_x0_m",
        "sfs_stop_time_s",
        "sfs_speed_m_s",
    ):
        assert k in waves
    # what is measured on a grid is written on it: 0.0005, not 0.0004999999999999998
    on_grid = [summary[k] for k in ("shield_boundary_x_m", "collapse_rise_end_x_m")]
    on_grid += [waves[k] for k in ("sfs_final_x0_m", "sfs_max_x0_m", "sfs_stop_x0_m")]
    for v in on_grid:
        assert v is None or v == round(v, 8)
    voids = pd.read_csv(a / "voids.csv")
    assert len(voids) == summary["n_voids"]
    # the collapse counts recomputed here by the rule (a void is collapsed when it keeps
    # less than analysis.collapse_threshold of its initial free area) from the voids'
    # ratios, not from the flag written beside them (summary.json and voids.csv's flag
    # come from one array), and binned here by initial centre into collapse.csv's segments
    threshold = load_config(a / "config.toml").analysis.collapse_threshold
    by_rule = (voids.free_area_ratio_final < threshold * voids.free_area_ratio_initial).to_numpy()
    assert int(by_rule.sum()) == summary["n_collapsed"]
    seg = pd.read_csv(a / "collapse.csv")
    x = voids.x_m.to_numpy()
    last = seg.segment_end_m.iloc[-1]
    columns = ["segment_start_m", "segment_end_m", "n_voids", "n_collapsed"]
    for start, end, n, nc in seg[columns].to_numpy():
        inside = (x >= start) & ((x < end) | ((end == last) & (x == last)))
        assert (n, nc) == (inside.sum(), (inside & by_rule).sum()), (start, end)
    cracks = pd.read_csv(a / "cracks.csv")
    assert (cracks.transgranular + cracks.intergranular == cracks.broken_bonds).all()
    run_series = pd.read_csv(runs[1] / "series.csv")
    # the solver counts every region; the analysis the sample's own bonds (no flyer)
    assert cracks.broken_bonds_all_regions.iloc[-1] == run_series.broken_bonds.iloc[-1]
    assert 0 < cracks.broken_bonds.iloc[-1] < cracks.broken_bonds_all_regions.iloc[-1]
    frames = read_extxyz(a / "frames.extxyz")
    assert [f["info"]["Time"] for f in frames] == pytest.approx([10e-9, 30e-9], rel=1e-3)
    figs = {p.name for p in (runs[1] / "figures").iterdir()}
    assert {"profiles.png", "fronts.png", "damage_maps.png", "collapse.png", "gauges.png"} <= figs


@pytest.mark.slow
def test_comparison_of_runs(flyer_runs):
    runs, cmp_dir = flyer_runs
    table = pd.read_csv(cmp_dir / "comparison.csv")
    assert list(table["voids.porosity"]) == [0.05, 0.093]
    assert "seed" not in table.columns  # equal in both runs
    assert (cmp_dir / "comparison.png").is_file() and (cmp_dir / "collapse_ratio.png").is_file()


def test_grid_values_are_written_on_the_grid():
    from lsmshock.workflows.analyze import on_grid

    assert on_grid(0.0004999999999999998, 5e-5) == 0.0005
    assert on_grid(3 * 25e-6, 25e-6) == 7.5e-05 and repr(on_grid(3 * 25e-6, 25e-6)) == "7.5e-05"
    assert on_grid(None, 1e-5) is None and on_grid(float("nan"), 1e-5) is None


def test_analyze_refuses_bad_input(piston_run, tmp_path):
    runner = CliRunner()
    res = runner.invoke(app, ["analyze", str(tmp_path)])
    assert res.exit_code == 2 and "not a run directory" in res.output
    res = runner.invoke(app, ["analyze", str(piston_run), "--set", "voids.porosity=0.1"])
    assert res.exit_code == 2 and "only analysis.*" in res.output
    res = runner.invoke(app, ["analyze", str(piston_run), "--set", "analysis.segment_m=-1"])
    assert res.exit_code == 2 and "analysis.segment_m" in res.output


def test_end_time_cuts_the_analysis(piston_run):
    """analysis.end_time_s: the 'final' state is the last frame at or before it (runs last:
    it rewrites the piston run's analysis)."""
    res = CliRunner().invoke(
        app, ["analyze", str(piston_run), "--no-figures", "--set", "analysis.end_time_s=2e-8"]
    )
    assert res.exit_code == 0, res.output
    summary = json.loads((piston_run / "analysis" / "summary.json").read_text())
    assert summary["n_frames"] == 5 and summary["time_s"] == pytest.approx(20e-9, rel=1e-3)
    fronts = pd.read_csv(piston_run / "analysis" / "fronts.csv")
    assert fronts.time_s.max() == pytest.approx(20e-9, rel=1e-3)

"""``lsmshock analyze`` on real runs of the mini pzt scene (tests/configs/pzt_mini.toml,
40 ns, frames every 2 ns): the physics the analysis reports must be physics, not only
columns (voids, collapse, shielded length, the SFS front, the comparison table), and the
OVITO export is read back by a parser written here, not by lsmshock's own reader.

The mini scene at 40 ns (measured): 6 voids of 6 µm, free-area ratio 0.85-0.93 at the
start (the lattice covers part of a void's disc), 5 collapsed (the sixth at 57 µm keeps
0.52 of its area), shielded length 10 µm of 80 µm, the SFS front at 70 µm from 14 ns.
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import numba
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.config import load_config
from lsmshock.io.frames_h5 import frame_times, read_frame
from lsmshock.io.outdir import prepare_dir
from lsmshock.io.sample_h5 import read_sample
from lsmshock.workflows.run import run_directory
from lsmshock.workflows.sample_dir import write_sample_dir

ROOT = Path(__file__).resolve().parents[2]
MINI = ROOT / "tests" / "configs" / "pzt_mini.toml"
RUN = ["run.duration_s=40e-9", "output.frame_interval_s=2e-9"]
#: the analysis scaled to an 80 um sample of 6 um voids (defaults: 1.6 mm, 50 um voids)
ANALYSIS = [
    "analysis.segment_m=10e-6",
    "analysis.sfs_bin_m=2e-6",
    "analysis.sfs_smoothing_m=6e-6",
    "analysis.sfs_gap_m=12e-6",
    "analysis.sfs_stall_m=6e-6",
    "analysis.profile_times_s=[10e-9, 20e-9, 30e-9]",
    "analysis.map_times_s=[10e-9, 40e-9]",
]
#: OVITO's particle types, by region number (sample, piston, flyer, trap)
SPECIES = {0: "Sample", 1: "Piston", 2: "Flyer", 3: "Trap"}


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """Two mini runs (porosity 9.3 % and 5 %) analysed together: their directories and
    the comparison's."""
    base = tmp_path_factory.mktemp("mini_analysis")
    before = numba.get_num_threads()
    runs = []
    try:
        for porosity in (0.093, 0.05):
            out = base / f"p{porosity}"
            cfg = load_config(MINI, [*RUN, *ANALYSIS, f"voids.porosity={porosity}"])
            prepare_dir(out, overwrite=False)
            write_sample_dir(cfg, out, plot=False)
            assert run_directory(cfg, out, resume=False, threads=1).status == "completed"
            runs.append(out)
    finally:
        numba.set_num_threads(before)
    r = CliRunner().invoke(
        app, ["analyze", *map(str, runs), "--out", str(base / "cmp"), "--no-figures"]
    )
    assert r.exit_code == 0, r.output
    return runs, base / "cmp"


def test_voids_collapse_from_the_face(analysed):
    """Every void starts with a free-area ratio in a physical range (below 1: the lattice
    covers part of the disc; above 0.75 for a 6 µm void on a 1 µm lattice), ends with no
    more than it had, is called collapsed exactly when it kept less than
    analysis.collapse_threshold of it; at least one collapsed, and the collapsed lie
    nearer the impact face than the intact, on average."""
    runs, _ = analysed
    a = runs[0] / "analysis"
    cfg = load_config(a / "config.toml")
    voids = pd.read_csv(a / "voids.csv")
    sample = read_sample(runs[0] / "sample.h5")
    assert len(voids) == len(sample.void_diameter_m) > 1
    initial, final = voids.free_area_ratio_initial, voids.free_area_ratio_final
    assert ((initial > 0.75) & (initial < 1.0)).all()
    assert ((final >= 0) & (final <= initial)).all()
    threshold = cfg.analysis.collapse_threshold
    assert (voids.collapsed == (final < threshold * initial)).all()
    collapsed = voids[voids.collapsed]
    assert len(collapsed) >= 1
    intact = voids[~voids.collapsed]
    print(
        "\n  pzt_mini at 40 ns: "
        + ", ".join(f"x {x * 1e6:.0f} um {r:.2f}" for x, r in zip(voids.x_m, final, strict=True))
    )
    # the comparison needs voids of both kinds: measured 5 of 6 collapsed, the one at
    # 57 um intact (the module docstring); a scene (or a change) that collapses every
    # void, or none, tells nothing of where collapse starts, and fails here instead of
    # passing with the comparison skipped
    assert len(intact) >= 1, "every void collapsed: nothing to compare the collapsed with"
    assert collapsed.x_m.mean() < intact.x_m.mean()


def test_void_centres_follow_the_material(analysed):
    """voids.csv's current centre of each void is its initial centre moved by the mean
    displacement of its rim at the last frame, the rim found here by the rule itself
    (sample particles that started d/2 to d/2 + 3 l from the centre, y periodic), and the
    void nearest the face, which the shock has passed, has moved forward: a pass that
    kept the initial centres measures the free area where the void no longer is."""
    runs, _ = analysed
    voids = pd.read_csv(runs[0] / "analysis" / "voids.csv")
    sample = read_sample(runs[0] / "sample.h5")
    width, l = sample.width_m, sample.spacing_m  # the lattice's period, whole rows
    _, _, last = read_frame(runs[0] / "frames.h5", -1, ["position_m"])
    x0 = sample.position_m
    u = last["position_m"].astype(np.float64) - x0
    u[:, 1] = (u[:, 1] + width / 2) % width - width / 2
    for v in voids.itertuples():
        dy = (x0[:, 1] - v.y_m + width / 2) % width - width / 2
        r = np.hypot(x0[:, 0] - v.x_m, dy)
        rim = (sample.region == 0) & (r >= v.diameter_m / 2) & (r <= v.diameter_m / 2 + 3 * l)
        assert rim.sum() > 10
        want = np.array([v.x_m, v.y_m]) + u[rim].mean(axis=0)
        assert abs(v.x_now_m - want[0]) < 1e-3 * l, v.void_id
        dy_now = (v.y_now_m - want[1] + width / 2) % width - width / 2
        assert abs(dy_now) < 1e-3 * l, v.void_id
    first = voids.loc[voids.x_m.idxmin()]
    assert first.x_now_m - first.x_m > 0.1 * l, "the void nearest the face did not move"


def test_the_shielded_length_and_the_sfs_front(analysed):
    """0 < shielded length < sample length, the ratio is that length over the sample's,
    the boundary lies inside the sample; the SFS front (x0 of the severely fractured
    state's rear edge) never moves back towards the face."""
    runs, _ = analysed
    a = runs[0] / "analysis"
    summary = json.loads((a / "summary.json").read_text())
    length = load_config(runs[0] / "config.toml").lattice.length_m
    assert 0 < summary["shielded_length_m"] < length
    assert summary["shield_ratio"] == pytest.approx(summary["shielded_length_m"] / length)
    assert 0 < summary["shield_boundary_x_m"] < length
    assert summary["n_collapsed"] >= 1
    fronts = pd.read_csv(a / "fronts.csv")
    sfs = fronts.sfs_front_x0_m.dropna().to_numpy()
    assert len(sfs) > 10 and sfs.max() > 0
    assert np.all(np.diff(sfs) >= 0)
    assert sfs.max() <= length


def test_the_comparison_table_is_each_runs_summary(analysed):
    runs, cmp_dir = analysed
    table = pd.read_csv(cmp_dir / "comparison.csv")
    assert list(table["voids.porosity"]) == [0.093, 0.05]
    summary_keys = ("shielded_length_m", "shield_ratio", "mean_damage", "n_voids", "n_collapsed")
    for k, run in enumerate(runs):
        summary = json.loads((run / "analysis" / "summary.json").read_text())
        for key in summary_keys:
            # comparison.csv holds 9 significant digits
            assert table[key].iloc[k] == pytest.approx(summary[key], rel=1e-8), (run, key)
    assert table.n_voids.iloc[0] > table.n_voids.iloc[1]  # 9.3 % against 5 %


def parse_extxyz(path: Path) -> list[dict]:
    """A minimal extended-XYZ reader (the format as OVITO and ASE define it): per frame a
    count line, a comment line of key=value pairs (values may be quoted), and one line per
    particle whose columns the Properties key names (name:type:count)."""
    lines = path.read_text().splitlines()
    frames, i = [], 0
    while i < len(lines):
        n = int(lines[i])
        info = dict(item.split("=", 1) for item in shlex.split(lines[i + 1]))
        rows = [line.split() for line in lines[i + 2 : i + 2 + n]]
        assert len(rows) == n
        spec = info["Properties"].split(":")
        columns, c = {}, 0
        for name, kind, count in zip(spec[::3], spec[1::3], spec[2::3], strict=True):
            width = int(count)
            block = [r[c : c + width] for r in rows]
            cast = {"S": str, "I": int, "R": float, "L": lambda s: s in ("T", "True")}[kind]
            values = np.array([[cast(v) for v in r] for r in block], dtype=object)
            columns[name] = values[:, 0] if width == 1 else values
            c += width
        assert all(len(r) == c for r in rows)
        frames.append({"n": n, "info": info, "columns": columns})
        i += 2 + n
    return frames


def test_the_ovito_export_read_by_an_independent_parser(analysed):
    """analysis/frames.extxyz, as `analyze` writes it: a frame per map time (the nearest
    run frame), every particle, species by region, positions in µm and velocities in m/s
    as frames.h5 holds them (8 significant digits), a cell periodic in y, as wide as the
    sample, that holds the particles along x."""
    runs, _ = analysed
    run = runs[0]
    frames = parse_extxyz(run / "analysis" / "frames.extxyz")
    sample = read_sample(run / "sample.h5")
    steps, times = frame_times(run / "frames.h5")
    wanted = [10e-9, 40e-9]
    assert len(frames) == len(wanted)
    for frame, t in zip(frames, wanted, strict=True):
        k = int(np.argmin(np.abs(times - t)))
        assert float(frame["info"]["Time"]) == pytest.approx(times[k], rel=1e-9)
        assert frame["n"] == sample.n_particles
        assert frame["info"]["pbc"] == "F T F"
        assert "pos:um" in frame["info"]["units"] and "velo:m/s" in frame["info"]["units"]
        cols = frame["columns"]
        assert list(cols["species"]) == [SPECIES[int(r)] for r in sample.region]
        _, _, arrays = read_frame(run / "frames.h5", k, ["position_m", "velocity_m_s"])
        pos = np.array(cols["pos"], dtype=float)
        np.testing.assert_allclose(pos[:, :2], arrays["position_m"] * 1e6, rtol=1e-7, atol=1e-7)
        assert np.all(pos[:, 2] == 0)
        velo = np.array(cols["velo"], dtype=float)
        np.testing.assert_allclose(velo[:, :2], arrays["velocity_m_s"], rtol=1e-7, atol=1e-6)
        cell = np.array(frame["info"]["Lattice"].split(), dtype=float).reshape(3, 3)
        origin = np.array(frame["info"]["Origin"].split(), dtype=float)
        assert cell[1, 1] == pytest.approx(sample.width_m * 1e6, rel=1e-8)
        # the cell holds the particles along x (not periodic; to the 8 digits written)
        tol = 1e-5  # um
        assert np.all(pos[:, 0] >= origin[0] - tol)
        assert np.all(pos[:, 0] <= origin[0] + cell[0, 0] + tol)

"""``lsmshock analyze --movie`` on a short run of configs/small.toml: the GIF (the writer
without ffmpeg) holds one movie frame per stored frame; the default draws it only with the
figures and from 10 frames up; the help says so and offers an analysis.* override."""

from __future__ import annotations

from pathlib import Path

import pytest
from PIL import Image
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.config import load_config
from lsmshock.io.frames_h5 import frame_count
from lsmshock.io.outdir import prepare_dir
from lsmshock.workflows import analyze_figures
from lsmshock.workflows.run import run_directory
from lsmshock.workflows.sample_dir import write_sample_dir

ROOT = Path(__file__).resolve().parents[2]
SHORT = [  # a quarter of small.toml's scene, 12 ns, a frame every 2 ns
    "lattice.length_m=60e-6",
    "lattice.width_m=30e-6",
    "voids.tolerance=0.03",  # 8 µm voids in a 60 x 30 µm sample: porosity in steps of 2.8 %
    "loading.flyer_thickness_m=15e-6",
    "loading.trap_length_m=10e-6",
    "run.duration_s=12e-9",
    "output.frame_interval_s=2e-9",
    "analysis.velocity_window_m=[0.0, 20e-6, 0.0, 20e-6]",
]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("movie") / "short"
    cfg = load_config(ROOT / "configs" / "small.toml", SHORT)
    prepare_dir(out, overwrite=False)
    write_sample_dir(cfg, out, plot=False)
    assert run_directory(cfg, out, resume=False, threads=1).status == "completed"
    return out


@pytest.fixture
def no_ffmpeg(monkeypatch):
    """The GIF writer, whether or not this machine has ffmpeg."""
    from lsmshock.plots import movie

    monkeypatch.setattr(movie, "ffmpeg_available", lambda: False)


def _gif_frames(path: Path) -> int:
    with Image.open(path) as im:
        assert im.format == "GIF"
        return im.n_frames


@pytest.mark.slow
def test_movie_has_one_frame_per_stored_frame(short_run, no_ffmpeg):
    res = CliRunner().invoke(
        app, ["analyze", str(short_run), "--no-figures", "--movie"], catch_exceptions=False
    )
    assert res.exit_code == 0, res.output
    gif = short_run / "figures" / "shock.gif"
    n = frame_count(short_run / "frames.h5")
    assert n >= 6  # 0, 2, ..., 12 ns
    assert _gif_frames(gif) == n
    assert f"movie of {n} frames" in res.output
    assert not list((short_run / "figures").glob("*.png"))  # --no-figures: the movie only
    assert not list((short_run / "figures").glob(".*"))  # no temporary file left


@pytest.mark.slow
def test_movie_by_default_only_with_figures_from_enough_frames(short_run, no_ffmpeg, monkeypatch):
    fig_dir = short_run / "figures"
    fig_dir.mkdir(exist_ok=True)
    (fig_dir / "shock.gif").write_bytes(b"an earlier analysis's movie")
    runner = CliRunner()
    res = runner.invoke(app, ["analyze", str(short_run), "--no-figures"])
    assert res.exit_code == 0, res.output
    assert (fig_dir / "shock.gif").read_bytes() == b"an earlier analysis's movie"  # untouched
    drawn = []  # the PNG figures are not what this test is about: count the calls
    monkeypatch.setattr(analyze_figures, "draw_all", lambda *args: drawn.append(1) or [])
    n = frame_count(short_run / "frames.h5")
    monkeypatch.setattr(analyze_figures, "MOVIE_MIN_FRAMES", n)  # as many as the run has: on
    res = runner.invoke(app, ["analyze", str(short_run)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert _gif_frames(fig_dir / "shock.gif") == n
    assert len(drawn) == 1
    monkeypatch.setattr(analyze_figures, "MOVIE_MIN_FRAMES", n + 1)  # too few frames: off
    res = runner.invoke(app, ["analyze", str(short_run)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert not (fig_dir / "shock.gif").exists()  # the stale movie went with the old figures


def test_analyze_help_names_the_movie_and_an_analysis_override():
    res = CliRunner().invoke(app, ["analyze", "--help"], terminal_width=200)
    assert res.exit_code == 0
    text = " ".join(res.output.split())
    assert "--movie" in text and "10 frames or more" in text
    assert analyze_figures.MOVIE_MIN_FRAMES == 10  # what the help says
    assert "--set analysis." in text and "voids.porosity" not in text

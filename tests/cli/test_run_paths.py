"""``lsmshock run`` on its success paths, through the command line (Typer's CliRunner, and
a real process for the signal): a run's directory and exit 0, ``--overwrite``,
``--resume``, a blow-up's exit 3, SIGINT's 130, ``run --sample`` with the config the
sample was built from and with another. The scene is tests/configs/pzt_mini.toml (the
shipped pzt_9p3 scene at 1/20 of its size, a second a run)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pytest
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.config import load_config
from lsmshock.io.frames_h5 import frame_count
from lsmshock.io.run_dir import RUN_FILES
from lsmshock.network import Network

ROOT = Path(__file__).resolve().parents[2]
MINI = str(ROOT / "tests" / "configs" / "pzt_mini.toml")
ONE = ["--threads", "1"]
runner = CliRunner()


@pytest.fixture(autouse=True, scope="module")
def keep_the_thread_count():
    before = numba.get_num_threads()
    yield
    numba.set_num_threads(before)


def run_json(out: Path) -> dict:
    return json.loads((out / "run.json").read_text())


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A completed ``lsmshock run`` of the mini scene: (directory, CliRunner result)."""
    out = tmp_path_factory.mktemp("paths") / "run"
    return out, runner.invoke(app, ["run", MINI, "--out", str(out), *ONE])


def test_run_writes_its_directory_and_exits_0(finished):
    out, r = finished
    assert r.exit_code == 0, r.output
    for name in RUN_FILES:
        assert (out / name).is_file(), name
    info = run_json(out)
    assert info["status"] == "completed" and info["threads"] == 1
    assert info["step"] == info["steps_total"] > 0
    assert frame_count(out / "frames.h5") == info["n_frames"]
    assert f"{out}: completed, {info['step']:,} steps" in r.output
    # the resolved config is the one asked for, and says what made it
    assert load_config(out / "config.toml") == load_config(MINI)
    assert "pzt_mini.toml" in (out / "config.toml").read_text()
    assert "completed: step" in (out / "log.txt").read_text()


def test_an_existing_run_is_kept_unless_overwrite(finished):
    """Without --overwrite the finished run is refused (exit 2) and left as it was; with
    it, the directory holds the new run only (the frames of the old one are gone)."""
    out, _ = finished
    before = run_json(out)
    r = runner.invoke(app, ["run", MINI, "--out", str(out), *ONE])
    assert r.exit_code == 2 and "--overwrite" in r.output
    assert run_json(out) == before
    again = out.parent / "again"
    r = runner.invoke(app, ["run", MINI, "--out", str(again), *ONE])
    assert r.exit_code == 0, r.output
    short = ["--set", "run.duration_s=8e-9"]
    r = runner.invoke(app, ["run", MINI, "--out", str(again), *ONE, "--overwrite", *short])
    assert r.exit_code == 0, r.output
    info = run_json(again)
    assert info["status"] == "completed" and info["step"] < before["step"]
    assert frame_count(again / "frames.h5") == info["n_frames"] < before["n_frames"]
    assert load_config(again / "config.toml").run.duration_s == 8e-9
    with (again / "series.csv").open() as fh:
        assert int(fh.readlines()[-1].split(",")[1]) == info["step"]
    r = runner.invoke(app, ["run", MINI, "--out", str(again), "--overwrite", "--resume"])
    assert r.exit_code == 2 and "exclude each other" in r.output


def test_resume_of_a_finished_run_changes_nothing(finished):
    """--resume of a completed run steps nothing and exits 0, its state untouched."""
    out, _ = finished
    before = run_json(out)
    series = (out / "series.csv").read_text()
    r = runner.invoke(app, ["run", MINI, "--out", str(out), *ONE, "--resume"])
    assert r.exit_code == 0, r.output
    info = run_json(out)
    assert info["status"] == "completed" and info["steps_this_session"] == 0
    assert info["state_sha256"] == before["state_sha256"] and info["step"] == before["step"]
    assert (out / "series.csv").read_text() == series
    assert frame_count(out / "frames.h5") == before["n_frames"]


def test_resume_without_a_run_is_refused(tmp_path):
    r = runner.invoke(app, ["run", MINI, "--out", str(tmp_path / "none"), "--resume"])
    assert r.exit_code == 2 and "does not exist" in r.output
    assert not (tmp_path / "none").exists()
    r = runner.invoke(app, ["build-sample", MINI, "--out", str(tmp_path / "s"), "--no-plot"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["run", MINI, "--out", str(tmp_path / "s"), "--resume"])
    assert r.exit_code == 2 and "no checkpoint.npz" in r.output


def test_a_blowup_exits_3_naming_the_step_and_the_remedy(tmp_path, monkeypatch):
    """Every dt the config accepts is stable: run.dt_s above the bound is refused (exit
    2), and the bound lies 1.4x below the true limit (tests/physics/test_extremes.py), so
    no dt_s can be "above the limit but below the bound". With the refusal lifted (the
    bound reported 10x higher, as a user could only do in the code) dt = 2 x the bound is
    past the limit: the run must end as a blow-up, exit 3, not complete."""
    bound = Network.stable_dt
    cfg = load_config(MINI)
    from lsmshock.network import build_network
    from lsmshock.sample import build_sample

    true_bound = bound(build_network(build_sample(cfg)[0], cfg))
    dt = ["--set", f"run.dt_s={2 * true_bound!r}"]
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", MINI, "--out", str(tmp_path / "refused"), *ONE, *dt])
    assert r.exit_code == 2 and "stability bound" in r.output
    monkeypatch.setattr(Network, "stable_dt", lambda self: 10.0 * bound(self))
    r = runner.invoke(app, ["run", MINI, "--out", str(out), *ONE, *dt])
    assert r.exit_code == 3, r.output
    assert "blow-up at step" in r.output and "smaller time step" in r.output
    info = run_json(out)
    assert info["status"] == "blowup" and info["step"] < info["steps_total"]
    assert "blow-up" in info["message"] and (out / "checkpoint.npz").is_file()


@pytest.mark.slow
def test_sigint_stops_the_process_with_130_and_a_checkpoint(tmp_path):
    """A real ``lsmshock run`` process, sent SIGINT while it steps, checkpoints and exits
    130 (the run is made long, 2 µs, so that it is still stepping when the signal comes;
    the signal is sent once the log shows the loop has written a frame)."""
    out = tmp_path / "run"
    args = ["run", MINI, "--out", str(out), *ONE, "--set", "run.duration_s=2e-6"]
    args += ["--set", "output.frame_interval_s=1e-9"]
    code = "import sys; from lsmshock.cli import main; sys.argv[0] = 'lsmshock'; main()"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        deadline = time.monotonic() + 600  # a cold Numba cache compiles for a minute
        log = out / "log.txt"
        while not (log.is_file() and "frame 1:" in log.read_text()):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run wrote no frame"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    info = run_json(out)
    assert info["status"] == "interrupted" and 0 < info["step"] < info["steps_total"]
    assert "continue with --resume" in err
    with np.load(out / "checkpoint.npz") as z:
        assert int(z["step"]) == info["step"]
    assert frame_count(out / "frames.h5") == info["n_frames"] >= 2


@pytest.fixture(scope="module")
def mini_sample(tmp_path_factory):
    out = tmp_path_factory.mktemp("mini_sample") / "s"
    r = runner.invoke(app, ["build-sample", MINI, "--out", str(out), "--no-plot"])
    assert r.exit_code == 0, r.output
    return out / "sample.h5"


def test_run_sample_with_its_config_is_the_run_of_the_config(mini_sample, finished):
    """``run --sample`` with the config the sample was built from: exit 0, the sample
    copied as it is, and the run the config alone gives, bit for bit."""
    ref, _ = finished
    out = mini_sample.parent.parent / "run"
    r = runner.invoke(app, ["run", MINI, "--sample", str(mini_sample), "--out", str(out), *ONE])
    assert r.exit_code == 0, r.output
    assert (out / "sample.h5").read_bytes() == mini_sample.read_bytes()
    assert run_json(out)["state_sha256"] == run_json(ref)["state_sha256"]
    assert (out / "series.csv").read_text() == (ref / "series.csv").read_text()


@pytest.mark.parametrize(
    ("override", "key", "built_with", "says"),
    [
        ("loading.trap_length_m=2e-5", "loading.trap_length_m", "1e-05", "2e-05"),
        ("fracture.gb_energy_j_m2=2", "fracture.gb_energy_j_m2", "1.0", "2"),
    ],
)
def test_run_sample_with_another_config_is_refused(
    mini_sample, tmp_path, override, key, built_with, says
):
    """A config that builds another sample (another trap, other GB thresholds baked into
    the sample) is refused, exit 2, naming the key and both values, and no directory is
    made (issue 15: one source of truth for the material)."""
    out = tmp_path / "run"
    args = ["run", MINI, "--sample", str(mini_sample), "--out", str(out), "--set", override]
    r = runner.invoke(app, [*args, *ONE])
    assert r.exit_code == 2, r.output
    line = next(x for x in r.output.splitlines() if x.strip().startswith(f"{key}:"))
    assert built_with in line and says in line
    assert not out.exists()

"""``run --sample``: a sample is run only under the config it was built from; the run
directory keeps the network it stepped (network.h5), and analysis reads that."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.config import load_config
from lsmshock.io.network_h5 import read_network, write_network
from lsmshock.network import build_network
from lsmshock.sample import build_sample

ROOT = Path(__file__).resolve().parents[2]
SMALL = str(ROOT / "configs" / "small.toml")
SHORT = ["--set", "run.duration_s=2e-9", "--set", "output.frame_interval_s=1e-9"]
runner = CliRunner()


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("sample") / "s"
    r = runner.invoke(app, ["build-sample", SMALL, "--out", str(out), "--no-plot"])
    assert r.exit_code == 0, r.output
    return out / "sample.h5"


def test_a_matching_config_runs_the_given_sample(built, tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", SMALL, "--sample", str(built), "--out", str(out), *SHORT])
    assert r.exit_code == 0, r.output
    assert (out / "sample.h5").read_bytes() == built.read_bytes()
    assert (out / "network.h5").is_file()


@pytest.mark.parametrize(
    ("override", "key", "built_with", "says"),
    [
        ("fracture.grain_energy_j_m2=40", "fracture.grain_energy_j_m2", "4.0", "40.0"),
        ("seed=8", "seed", "7", "8"),
        ("voids.porosity=0.05", "voids.porosity", "0.093", "0.05"),
        ("loading.trap_length_m=1e-5", "loading.trap_length_m", "0.0", "1e-05"),
    ],
)
def test_a_config_that_builds_another_sample_is_refused(
    built, tmp_path, override, key, built_with, says
):
    """Exit 2 naming the key and both values, and no run directory left behind."""
    out = tmp_path / "run"
    args = ["run", SMALL, "--sample", str(built), "--out", str(out), "--set", override]
    r = runner.invoke(app, [*args, *SHORT])
    assert r.exit_code == 2, r.output
    line = next(x for x in r.output.splitlines() if x.strip().startswith(f"{key}:"))
    assert built_with in line and says in line
    assert not out.exists()


def test_a_missing_sample_is_refused_without_a_directory(tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["run", SMALL, "--sample", str(tmp_path / "no.h5"), "--out", str(out)])
    assert r.exit_code == 2 and "no such file" in r.output
    assert not out.exists()


def test_network_h5_holds_the_network_bit_for_bit(tmp_path):
    cfg = load_config(SMALL)
    net = build_network(build_sample(cfg)[0], cfg)
    write_network(tmp_path / "network.h5", net)
    back = read_network(tmp_path / "network.h5")
    for f in dataclasses.fields(net):
        a, b = getattr(net, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b), f.name
        else:
            assert a == b, f.name


def test_analysis_reads_the_network_of_the_run(built, tmp_path, monkeypatch):
    """With network.h5 in the run directory, analyze never rebuilds the network (a
    rebuild from the sample and the config could differ from what the run stepped)."""
    from lsmshock.workflows import analysis_pass

    out = tmp_path / "run"
    r = runner.invoke(app, ["run", SMALL, "--sample", str(built), "--out", str(out), *SHORT])
    assert r.exit_code == 0, r.output

    def no_rebuild(*_a, **_k):
        raise AssertionError("analysis rebuilt the network")

    monkeypatch.setattr(analysis_pass, "build_network", no_rebuild)
    st = analysis_pass.load_static(out, load_config(out / "config.toml"))
    assert np.array_equal(st.neighbour, read_network(out / "network.h5").neighbour)


def test_more_threads_than_this_process_may_use_are_refused_before_any_work(tmp_path):
    """``--threads`` above the CPUs of the process (lsmshock/threads.py) exits 2 naming
    the option and the range, and makes no directory."""
    from lsmshock.threads import max_threads

    out = tmp_path / "run"
    n = max_threads() + 1
    r = runner.invoke(app, ["run", SMALL, "--out", str(out), "--threads", str(n), *SHORT])
    assert r.exit_code == 2 and f"--threads {n}" in r.output and "between 1 and" in r.output
    assert not out.exists()


def test_the_default_thread_count_respects_slurm(monkeypatch):
    from lsmshock import threads

    monkeypatch.setenv("SLURM_CPUS_PER_TASK", "1")
    assert threads.available_cpus() == 1
    monkeypatch.setenv("SLURM_CPUS_PER_TASK", "not a number")
    assert threads.available_cpus() >= 1
    monkeypatch.delenv("SLURM_CPUS_PER_TASK")
    assert threads.default_threads() <= threads.max_threads()


def test_importing_lsmshock_makes_openmp_barriers_sleep():
    """OMP_WAIT_POLICY is PASSIVE after import unless the user chose otherwise
    (README "Measured": two runs side by side keep about half the machine each)."""
    import os
    import subprocess
    import sys

    code = "import os, lsmshock; print(os.environ['OMP_WAIT_POLICY'])"
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "PASSIVE"
    env["OMP_WAIT_POLICY"] = "ACTIVE"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "ACTIVE"

"""A run under the rotational spring law end to end: θ and ω survive a checkpoint bit for
bit, one and two threads agree, the frames carry the rotation, the series closes its
energy ledger with the fracture energy, and ``analyze`` reads the run."""

from __future__ import annotations

import csv

import numba
import pytest
from test_run import SHORT, run_in
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.io.frames_h5 import read_frame

ROTATIONAL = [*SHORT, "model.law=rotational"]


@pytest.fixture(scope="module")
def rotational_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rot") / "run"
    return out, run_in(out, ROTATIONAL, threads=2)


def test_interrupt_then_resume_is_bitwise_identical(tmp_path, rotational_run):
    _, ref = rotational_run
    first = run_in(tmp_path / "run", ROTATIONAL, threads=2, interrupt_at=60)
    assert first.status == "interrupted" and first.summary["step"] < ref.summary["step"]
    second = run_in(tmp_path / "run", ROTATIONAL, threads=2, resume=True)
    assert second.status == "completed"
    assert second.summary["state_sha256"] == ref.summary["state_sha256"]


def test_one_and_two_threads_give_the_same_state(tmp_path, rotational_run):
    _, ref = rotational_run
    try:
        one = run_in(tmp_path / "one", ROTATIONAL, threads=1)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert one.summary["state_sha256"] == ref.summary["state_sha256"]


def test_frames_and_series_carry_the_rotation_and_the_fracture_energy(rotational_run):
    out, ref = rotational_run
    _, _, arrays = read_frame(out / "frames.h5", -1)
    assert abs(arrays["rotation_rad"]).max() > 0
    assert abs(arrays["angular_velocity_rad_s"]).max() > 0
    assert "rotation_rad" in (out / "frames.xdmf").read_text()
    with (out / "series.csv").open() as fh:
        last = {k: float(v) for k, v in list(csv.DictReader(fh))[-1].items()}
    assert last["broken_bonds"] > 0 and last["fracture_energy_j"] > 0
    put_in = last["work_done_j"] + last["initial_kinetic_energy_j"]
    # the ledger closes to the integration error (small.toml's dt 0.2 x the bound)
    assert abs(last["unaccounted_energy_j"]) < 1e-2 * put_in


def test_analyze_reads_a_rotational_run(rotational_run):
    out, _ = rotational_run
    r = CliRunner().invoke(app, ["analyze", str(out), "--no-figures"])
    assert r.exit_code == 0, r.output
    assert (out / "analysis" / "summary.json").is_file()

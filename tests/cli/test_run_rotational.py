"""A run under the rotational spring law end to end: θ and ω survive a checkpoint bit for
bit, one and two threads agree, the frames carry the rotation, the series closes its
energy ledger with the fracture energy, and ``analyze`` reads the run: its OVITO export
carries θ and ω as stored, and its relative-velocity maps are drawn over the spin."""

from __future__ import annotations

import csv

import numba
import numpy as np
import pytest
from test_run import SHORT, run_in
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.io.extxyz import read_extxyz
from lsmshock.io.frames_h5 import frame_times, read_frame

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


def test_analyze_exports_the_rotation_and_draws_the_spin(rotational_run):
    """``analyze`` of the rotational run: the OVITO export (analysis/frames.extxyz) has a
    ``rotation_rad`` and an ``angular_velocity_rad_s`` column at each map frame, equal to
    frames.h5's float32 values to the export's 8 significant digits; the relative-velocity
    figure of each map frame is drawn (over the cell-mean ω)."""
    out, _ = rotational_run
    r = CliRunner().invoke(app, ["analyze", str(out), "--no-movie"])
    assert r.exit_code == 0, r.output
    assert (out / "analysis" / "summary.json").is_file()
    assert "not drawn" not in r.output, r.output  # every figure drew
    exported = read_extxyz(out / "analysis" / "frames.extxyz")
    _, times = frame_times(out / "frames.h5")
    assert exported
    for frame in exported:
        names = [name for name, _, _ in frame["info"]["Properties"]]
        assert names[-2:] == ["rotation_rad", "angular_velocity_rad_s"]
        k = int(np.argmin(np.abs(times - frame["info"]["Time"])))
        _, _, stored = read_frame(out / "frames.h5", k)
        for name in ("rotation_rad", "angular_velocity_rad_s"):
            want = stored[name].astype(np.float64)
            np.testing.assert_allclose(frame["arrays"][name], want, rtol=1e-7, atol=0)  # %.8g
        assert np.abs(frame["arrays"]["angular_velocity_rad_s"]).max() > 0 or k == 0
    maps = sorted((out / "figures").glob("relative_velocity_*ns.png"))
    assert len(maps) == len(exported)

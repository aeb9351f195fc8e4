"""The run directory: its contract, interruption and resume, thread-count identity,
blow-up reporting, and a CI regression run of configs/small.toml."""

from __future__ import annotations

import csv
import json
import os
import signal
from pathlib import Path

import numba
import pytest
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.config import load_config
from lsmshock.io.frames_h5 import frame_count, read_frame
from lsmshock.io.outdir import prepare_dir
from lsmshock.io.run_dir import RUN_FILES
from lsmshock.observables import SERIES_COLUMNS
from lsmshock.workflows.run import run_directory, simulation_at_checkpoint
from lsmshock.workflows.sample_dir import write_sample_dir

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "configs" / "small.toml"
SHORT = [
    "run.duration_s=3e-9",
    "run.chunk_steps=25",
    "output.frame_interval_s=1e-9",
    "output.series_interval_s=0.5e-9",
    "loading.velocity_m_s=300",
]
GOLDEN = Path(__file__).with_name("golden") / "small_regression.json"


def run_in(tmp: Path, sets=SHORT, threads=None, interrupt_at=None, resume=False):
    cfg = load_config(SMALL, list(sets))
    if not resume:
        prepare_dir(tmp, overwrite=False)
        write_sample_dir(cfg, tmp, plot=False)

    def progress(p):
        if interrupt_at is not None and p["step"] >= interrupt_at:
            os.kill(os.getpid(), signal.SIGINT)

    return run_directory(cfg, tmp, resume=resume, threads=threads, progress=progress)


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    return out, run_in(out, threads=2)


def test_run_directory_contract(reference_run):
    out, result = reference_run
    assert result.status == "completed" and result.exit_code == 0
    for name in set(RUN_FILES) - {"sample.png"}:  # run_in builds the sample unplotted
        assert (out / name).is_file(), name
    info = json.loads((out / "run.json").read_text())
    for key in (
        "status",
        "versions",
        "threads",
        "step",
        "particles",
        "bonds",
        "wall_s",
        "bond_updates_per_s",
        "state_sha256",
    ):
        assert key in info, key
    with (out / "series.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == SERIES_COLUMNS
    assert int(rows[-1]["step"]) == info["step"] and len(rows) >= 6
    assert int(rows[-1]["broken_bonds"]) > 0  # 300 m/s breaks bonds
    total, every = info["steps_total"], round(1e-9 / info["dt_s"])
    expected_frames = 1 + total // every + (total % every > 0)  # t = 0, every ns, the end
    assert frame_count(out / "frames.h5") == info["n_frames"] == expected_frames
    step, time_s, arrays = read_frame(out / "frames.h5", -1)
    assert step == info["step"] and arrays["stress_pa"].shape == (info["particles"], 3)
    assert arrays["bond_state"].dtype.name == "uint8"


def test_interrupt_then_resume_is_bitwise_identical(tmp_path, reference_run):
    _, ref = reference_run
    first = run_in(tmp_path / "run", threads=2, interrupt_at=60)
    assert first.status == "interrupted" and first.exit_code == 130
    assert first.summary["step"] < ref.summary["step"]
    second = run_in(tmp_path / "run", threads=2, resume=True)
    assert second.status == "completed"
    assert second.summary["state_sha256"] == ref.summary["state_sha256"]
    assert frame_count(tmp_path / "run" / "frames.h5") == ref.summary["n_frames"]
    with (tmp_path / "run" / "series.csv").open() as fh:
        steps = [int(r["step"]) for r in csv.DictReader(fh)]
    assert steps == sorted(set(steps))  # no row written twice


def test_a_run_directory_reopens_at_its_checkpoint(reference_run):
    """simulation_at_checkpoint (what the profiling scripts time) gives the run's final
    state: the same step and state hash as run.json's."""
    out, ref = reference_run
    sim = simulation_at_checkpoint(out)
    assert sim.step == ref.summary["step"]
    assert sim.state_sha256() == ref.summary["state_sha256"]


def test_one_and_two_threads_give_the_same_state(tmp_path, reference_run):
    _, ref = reference_run
    try:
        one = run_in(tmp_path / "one", threads=1)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert one.summary["threads"] == 1 and ref.summary["threads"] == 2
    assert one.summary["state_sha256"] == ref.summary["state_sha256"]


def test_resume_refuses_a_changed_config(tmp_path, reference_run):
    out, _ = reference_run
    runner = CliRunner()
    r = runner.invoke(
        app,
        [
            "run",
            str(SMALL),
            "--out",
            str(out),
            "--resume",
            *[a for s in SHORT for a in ("--set", s)],
            "--set",
            "contact.friction=0.1",
        ],
    )
    assert r.exit_code == 2 and "config differs" in r.output


def test_cli_refuses_existing_directory_and_large_dt(tmp_path, reference_run):
    out, _ = reference_run
    runner = CliRunner()
    r = runner.invoke(app, ["run", str(SMALL), "--out", str(out)])
    assert r.exit_code == 2 and "--overwrite" in r.output
    r = runner.invoke(
        app, ["run", str(SMALL), "--out", str(tmp_path / "dt"), "--set", "run.dt_s=1e-9"]
    )
    assert r.exit_code == 2 and "stability bound" in r.output


def test_blowup_ends_with_its_status_and_exit_code(tmp_path, monkeypatch):
    from lsmshock.network import Network

    bound = Network.stable_dt
    monkeypatch.setattr(Network, "stable_dt", lambda self: 10 * bound(self))
    result = run_in(tmp_path / "run", sets=[*SHORT, "run.dt_safety=0.25"])
    assert result.status == "blowup" and result.exit_code == 3
    assert "smaller time step" in result.message and "step" in result.message
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["status"] == "blowup"


def regression_figures(tmp: Path) -> dict:
    result = run_in(tmp, sets=["run.duration_s=30e-9", "loading.velocity_m_s=300"])
    with (tmp / "series.csv").open() as fh:
        last = list(csv.DictReader(fh))[-1]
    keys = (
        "broken_bonds",
        "broken_gb_bonds",
        "kinetic_energy_j",
        "elastic_energy_j",
        "dissipated_energy_j",
        "momentum_x_kg_m_s",
        "rear_velocity_m_s",
    )
    return {"step": result.summary["step"], **{k: float(last[k]) for k in keys}}


#: Relative tolerances. Five runs that differ only in rounding (run.chunk_steps = 50, 100,
#: 200, 400, 999 regroup the fused half kicks) agree to 1e-10 and to the bond (measured
#: 2026-12-12, after broken bonds got their slot contacts; before, stale pair lists
#: made the run chaotic, with a 7.6 % spread in elastic energy; re-checked 2026-12-13 with
#: the friction cap fixed in time, chunks of 50 and 999: 1e-9). The tolerances leave
#: room for another compiler or CPU, and still catch any change of the physics.
TOLERANCE = {
    "broken_bonds": 0.002,
    "broken_gb_bonds": 0.002,
    "kinetic_energy_j": 1e-6,
    "elastic_energy_j": 1e-5,
    "dissipated_energy_j": 1e-6,
    "momentum_x_kg_m_s": 1e-6,
}
REAR_VELOCITY_ABS = 1e-3  # m/s, of a rear surface moving at ~260 m/s


#: |p / p0 − 1| at 30 ns, p0 the flyer's momentum: the seed law's momentum drift after
#: surface breaks (tests/physics/test_tripwires.py), measured +2.008e-2; bounded a little
#: above, so that a change which makes it larger cannot be recorded into the golden
MOMENTUM_DRIFT_AT_MOST = 2.1e-2


def flyer_momentum(out: Path) -> float:
    """The flyer's momentum at impact from the sample alone: flyer particles x m x v_f,
    m = ρ (√3/2) l² t."""
    import numpy as np

    from lsmshock.io.sample_h5 import read_sample
    from lsmshock.sample.lattice import REGION_FLYER

    cfg = load_config(out / "config.toml")
    s = read_sample(out / "sample.h5")
    m = cfg.material.density_kg_m3 * np.sqrt(3) / 2 * s.spacing_m**2 * s.thickness_m
    return float(np.sum(s.region == REGION_FLYER)) * m * cfg.loading.velocity_m_s


def test_small_regression_run(tmp_path):
    """configs/small.toml for 30 ns against tests/cli/golden/small_regression.json, and
    its momentum against the flyer's, which no golden can move. With
    LSMSHOCK_WRITE_GOLDEN set the golden is rewritten from this run, once the momentum
    check has passed, and the test is skipped: it then compares nothing."""
    got = regression_figures(tmp_path / "run")
    p0 = flyer_momentum(tmp_path / "run")
    with (tmp_path / "run" / "series.csv").open() as fh:
        first = next(csv.DictReader(fh))
    assert float(first["momentum_x_kg_m_s"]) == pytest.approx(p0, rel=1e-12)
    drift = got["momentum_x_kg_m_s"] / p0 - 1
    assert abs(drift) < MOMENTUM_DRIFT_AT_MOST, f"p / p0 - 1 = {drift:.4g}"
    if os.environ.get("LSMSHOCK_WRITE_GOLDEN"):
        GOLDEN.write_text(json.dumps(got, indent=2) + "\n")
        pytest.skip(f"wrote {GOLDEN.name}; rerun without LSMSHOCK_WRITE_GOLDEN to compare")
    want = json.loads(GOLDEN.read_text())
    assert got["step"] == want["step"]
    for key, rel in TOLERANCE.items():
        assert got[key] == pytest.approx(want[key], rel=rel), key
    assert abs(got["rear_velocity_m_s"] - want["rear_velocity_m_s"]) < REAR_VELOCITY_ABS


def test_results_do_not_depend_on_the_pair_list_cadence(tmp_path):
    """Broken bonds' partners touch from the step they break (slot contacts), so the
    pair-list rebuild cadence may not change the outcome; a stale list once let them
    overlap unseen and created energy at the next rebuild (26 % more broken bonds)."""
    rows = []
    for every in (1, 50):
        out = tmp_path / f"every{every}"
        run_in(
            out,
            sets=[
                "run.duration_s=10e-9",
                "loading.velocity_m_s=300",
                f"contact.rebuild_after_steps={every}",
            ],
        )
        with (out / "series.csv").open() as fh:
            rows.append(list(csv.DictReader(fh))[-1])
    a, b = rows
    assert int(a["broken_bonds"]) > 1000
    assert int(a["broken_bonds"]) == pytest.approx(int(b["broken_bonds"]), rel=0.01)
    put_in = float(a["initial_kinetic_energy_j"])
    for r in rows:
        assert abs(float(r["unaccounted_energy_j"])) < 0.03 * put_in

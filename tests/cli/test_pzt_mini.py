"""The shipped scene, scaled down: tests/configs/pzt_mini.toml is configs/pzt_9p3.toml at
1/20 of its size (a 150 m/s piston released after a square pulse, a momentum trap
ending in the absorbing dashpot, dt 0.9 x the bound, GB 1 J/m², friction), short
enough to run past the release in a second. What configs/small.toml (a flyer, a free
end, dt 0.2 x) cannot show: a stop before, at and after the release resumes through
checkpoint.npz onto the same trajectory, one and two threads agree, the energy ledger
closes across the release, and a golden records the run.
"""

from __future__ import annotations

import csv
import json
import os
import signal
from pathlib import Path

import numba
import numpy as np
import pytest
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.config import load_config
from lsmshock.io.frames_h5 import frame_count, frame_times, read_frame
from lsmshock.io.outdir import prepare_dir
from lsmshock.io.sample_h5 import read_sample
from lsmshock.sample.lattice import REGION_PISTON, REGION_TRAP
from lsmshock.workflows import run as run_module
from lsmshock.workflows.run import run_directory
from lsmshock.workflows.sample_dir import write_sample_dir

ROOT = Path(__file__).resolve().parents[2]
MINI = ROOT / "tests" / "configs" / "pzt_mini.toml"
PZT = ROOT / "configs" / "pzt_9p3.toml"
GOLDEN = Path(__file__).with_name("golden") / "pzt_mini_regression.json"
runner = CliRunner()


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """~2 000 particles step faster on one thread than on two (tests/cli/test_run.py shows
    the count does not change the result; test_one_and_two_threads_agree_bitwise checks it
    here)."""
    before = numba.get_num_threads()
    yield
    numba.set_num_threads(before)


def run_mini(out: Path, sets=(), threads=1, interrupt_at=None, resume=False):
    """run_directory of the mini scene in ``out``; with ``interrupt_at`` a SIGINT is sent
    to this process at the first chunk boundary at or past that step."""
    cfg = load_config(MINI, list(sets))
    if not resume:
        prepare_dir(out, overwrite=False)
        write_sample_dir(cfg, out, plot=False)

    def progress(p):
        if interrupt_at is not None and p["step"] >= interrupt_at:
            os.kill(os.getpid(), signal.SIGINT)

    return run_directory(cfg, out, resume=resume, threads=threads, progress=progress)


def release_step(info: dict) -> int:
    """The step at which the piston goes free: pulse_duration_s / dt rounded
    (loading.Drive), from the dt the run recorded."""
    return round(load_config(MINI).loading.pulse_duration_s / info["dt_s"])


def rows_of(out: Path) -> list[dict]:
    with (out / "series.csv").open() as fh:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def checkpoint_arrays(out: Path) -> dict:
    """Every array of checkpoint.npz but the run's wall-clock scalars."""
    with np.load(out / "checkpoint.npz") as z:
        return {k: z[k].copy() for k in z.files if k != "meta_wall_s"}


def assert_same_run(out: Path, ref_out: Path, ref_info: dict) -> None:
    """``out`` holds the run of ``ref_out`` bit for bit: the final state and every array
    of the checkpoint (ledger, bonds, pair list), every series.csv row, every frame."""
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "completed" and info["step"] == ref_info["step"]
    assert info["state_sha256"] == ref_info["state_sha256"]
    got, want = checkpoint_arrays(out), checkpoint_arrays(ref_out)
    assert sorted(got) == sorted(want)
    for k in want:
        assert np.array_equal(got[k], want[k]), k
    for name in want["acc"].dtype.names:
        assert got["acc"][name][0] == want["acc"][name][0], name
    assert (out / "series.csv").read_text() == (ref_out / "series.csv").read_text()
    n = frame_count(ref_out / "frames.h5")
    assert frame_count(out / "frames.h5") == n
    for k in range(n):
        a, b = read_frame(out / "frames.h5", k), read_frame(ref_out / "frames.h5", k)
        assert a[0] == b[0] and a[1] == b[1]
        for name in b[2]:
            assert np.array_equal(a[2][name], b[2][name]), (k, name)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("mini") / "run"
    result = run_mini(out)
    return out, result, json.loads((out / "run.json").read_text())


def test_the_mini_scene_keeps_what_pzt_9p3_sets():
    """The mini config differs from the shipped one only in its sizes and times: the
    material, the fracture energies, the drive, the trap's dashpot, dt and the contact
    law are pzt_9p3's (a change to one of them must be carried over, or this fails)."""
    mini, full = load_config(MINI), load_config(PZT)
    for section in ("material", "fracture", "model", "contact"):
        assert getattr(mini, section) == getattr(full, section), section
    for key in ("kind", "velocity_m_s", "right_boundary", "piston_columns", "piston_direction"):
        assert getattr(mini.loading, key) == getattr(full.loading, key), key
    assert mini.run.dt_safety == full.run.dt_safety and mini.run.dt_s is None
    assert mini.seed == full.seed and mini.lattice.spacing_m == full.lattice.spacing_m
    assert mini.voids.porosity == full.voids.porosity and mini.grains.enabled
    assert 0 < mini.loading.trap_length_m < mini.lattice.length_m
    assert 0 < mini.loading.pulse_duration_s < mini.run.duration_s / 2
    # a frame (a checkpoint, a chunk boundary) falls on the release step
    assert mini.output.frame_interval_s == mini.loading.pulse_duration_s


def test_the_reference_run_goes_past_the_release_into_the_trap(reference):
    """The run completes with bonds broken (grains and GBs), the release inside it at a
    frame, the dashpot and the friction dissipating, the trap moving; after the
    release nothing does work on the sample (the work is constant)."""
    out, result, info = reference
    assert result.status == "completed" and result.exit_code == 0 and info["threads"] == 1
    assert info["dt_s"] == pytest.approx(0.9 * info["dt_bound_s"], rel=1e-12)
    rel = release_step(info)
    assert 0 < rel < info["steps_total"] / 2
    steps, _ = frame_times(out / "frames.h5")
    assert rel in steps.tolist()
    rows = rows_of(out)
    last = rows[-1]
    assert last["broken_gb_bonds"] > 0 and last["broken_bonds"] > last["broken_gb_bonds"]
    after = [r["work_done_j"] for r in rows if r["step"] >= rel]
    assert len(after) > 10 and len(set(after)) == 1
    assert [r["work_done_j"] for r in rows if r["step"] < rel][-1] < after[0]
    acc = checkpoint_arrays(out)["acc"][0]
    assert acc["dashpot_j"] > 0.1 * last["work_done_j"] and acc["friction_j"] > 0
    sample = read_sample(out / "sample.h5")
    assert checkpoint_arrays(out)["v"][sample.region == REGION_TRAP, 0].mean() > 1.0  # m/s
    # at the release the piston keeps v_p; from then on it moves freely (it bounces back)
    piston = sample.region == REGION_PISTON
    k = steps.tolist().index(rel)
    at = read_frame(out / "frames.h5", k, ["velocity_m_s"])[2]["velocity_m_s"]
    assert np.all(at[piston] == [150.0, 0.0])
    later = read_frame(out / "frames.h5", k + 1, ["velocity_m_s"])[2]["velocity_m_s"]
    assert np.all(later[piston, 0] != 150.0)


#: where the run is stopped, relative to the release step R: at the last chunk boundary
#: before it, at R itself (a frame), at the first after
STOPS = {"before": -10, "at": 0, "after": 10}


def stopped_where(where: str, step: int, rel: int) -> None:
    if where == "before":
        assert step < rel
    elif where == "at":
        assert step == rel
    else:
        assert step > rel


@pytest.mark.parametrize("where", list(STOPS))
def test_sigint_around_the_release_resumes_bitwise(tmp_path, reference, where):
    """SIGINT before, at and after the release: exit 130 with a checkpoint, and the
    resumed run, restored from checkpoint.npz, is the uninterrupted one bit for bit
    (the piston released at the same step and its kinetic energy booked once)."""
    ref_out, _, ref_info = reference
    rel = release_step(ref_info)
    out = tmp_path / "run"
    first = run_mini(out, interrupt_at=rel + STOPS[where])
    assert first.status == "interrupted" and first.exit_code == 130
    stopped_where(where, first.summary["step"], rel)
    assert int(checkpoint_arrays(out)["step"]) == first.summary["step"]
    second = run_mini(out, resume=True)
    assert second.status == "completed" and second.exit_code == 0
    assert_same_run(out, ref_out, ref_info)


@pytest.fixture(scope="module")
def two_threads(tmp_path_factory):
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip(
            f"Numba has {numba.config.NUMBA_NUM_THREADS} thread (NUMBA_NUM_THREADS): "
            "a 2-thread run cannot be started"
        )
    out = tmp_path_factory.mktemp("two") / "run"
    assert run_mini(out, threads=2).summary["threads"] == 2
    return out


def test_one_and_two_threads_agree_bitwise(two_threads, reference):
    """Two threads step the same run as one, bit for bit: the state, the bonds, the pair
    list, the whole ledger (kernels/contact.py sums the friction power over fixed blocks
    in a fixed order, whatever the thread count), every frame and every series.csv column."""
    ref_out, _, ref_info = reference
    assert_same_run(two_threads, ref_out, ref_info)


@pytest.mark.parametrize("where", list(STOPS))
def test_sigint_through_the_cli_then_resume(tmp_path, reference, monkeypatch, where):
    """The same through ``lsmshock run``: the CLI's SIGINT handling exits 130 and
    ``--resume`` exits 0 with the uninterrupted run's state (the signal is sent from the
    run loop's progress callback, so it lands at a known step)."""
    ref_out, _, ref_info = reference
    rel = release_step(ref_info)
    out = tmp_path / "run"
    args = ["run", str(MINI), "--out", str(out), "--threads", "1"]
    real = run_module.run_directory

    def interrupting(*a, progress, **k):
        def send(p):
            progress(p)
            if p["step"] >= rel + STOPS[where]:
                os.kill(os.getpid(), signal.SIGINT)

        return real(*a, progress=send, **k)

    with monkeypatch.context() as m:
        m.setattr(run_module, "run_directory", interrupting)
        r = runner.invoke(app, args)
    assert r.exit_code == 130, r.output
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and "--resume" in r.output
    stopped_where(where, info["step"], rel)
    r = runner.invoke(app, [*args, "--resume"])
    assert r.exit_code == 0, r.output
    assert_same_run(out, ref_out, ref_info)


#: unaccounted energy / input on every series.csv row of the mini scene (dt 0.9 x the
#: bound, as shipped), the input being the run's (the last row's work + initial kinetic
#: energy): (lowest, highest) allowed, about 10 % beyond the measured extremes
#: (2026-12-24, one thread; see the test's docstring)
ENERGY_ROWS = {
    "seed": (-6.2e-3, 4.2e-2),  # measured -5.61e-3 (22.7 ns) .. +3.846e-2 (5.1 ns)
    "rotational": (-8.2e-4, 1.7e-3),  # measured -7.40e-4 (0.5 ns) .. +1.514e-3 (23.4 ns)
}


@pytest.fixture(scope="module")
def rotational(tmp_path_factory):
    """The mini scene under the rotational law (model.law = "rotational"), otherwise as
    shipped."""
    out = tmp_path_factory.mktemp("mini_rot") / "run"
    result = run_mini(out, sets=['model.law="rotational"'])
    assert result.status == "completed"
    return out


@pytest.mark.parametrize("law", list(ENERGY_ROWS))
def test_the_energy_ledger_closes_on_every_row(request, law):
    """The energy balance on every series.csv row, through the release: the unaccounted
    column is work + initial kinetic − kinetic − elastic − dissipated − fracture, and it
    stays within ENERGY_ROWS of the run's input. The piston's kinetic energy joins the
    work at the release: ½ M v_p² is 4 % of the input here, asserted above 3 %, so a
    release that dropped it (or booked it twice) moves every later row by that much and
    fails both laws.

    Measured 2026-12-24 (unaccounted / input; min .. max over the 53 rows, the end row):

    - seed law, dt 0.9 x: -5.61e-3 .. +3.846e-2 (at 5.1 ns, just after the release),
      +1.16e-3 at the end. This is the seed law's energy defect at surface breaks
      (docs/model.md §3a; tests/physics/test_tripwires.py), not integration error: the
      rotational law on the same scene is 25x smaller, and at dt 0.45 x the seed law's
      rows still span -2.51e-2 (the end) .. +3.05e-2, the fracture history having
      changed. Its end row alone is scatter, so every row is bounded, by the extremes.
    - rotational law, dt 0.9 x: -7.40e-4 .. +1.514e-3 (+1.48e-3 at the end); at dt 0.45 x
      -1.8e-4 .. +3.5e-4, at 0.2 x -3.4e-5 .. +6.8e-5: second-order integration error.
    """
    if law == "seed":
        out = request.getfixturevalue("reference")[0]
    else:
        out = request.getfixturevalue("rotational")
    rows = rows_of(out)
    put_in = rows[-1]["work_done_j"] + rows[-1]["initial_kinetic_energy_j"]
    assert rows[-1]["broken_bonds"] > 1000 and rows[-1]["broken_gb_bonds"] > 0
    held = ("kinetic_energy_j", "elastic_energy_j", "dissipated_energy_j", "fracture_energy_j")
    for r in rows:
        gap = r["work_done_j"] + r["initial_kinetic_energy_j"] - sum(r[k] for k in held)
        assert r["unaccounted_energy_j"] == pytest.approx(gap, abs=1e-12 * put_in), r["step"]
    u = np.array([r["unaccounted_energy_j"] for r in rows]) / put_in
    t = np.array([r["time_s"] for r in rows]) * 1e9
    sample = read_sample(out / "sample.h5")
    m = load_config(MINI).material.density_kg_m3 * sample.spacing_m**2 * np.sqrt(3) / 2
    m *= sample.thickness_m
    piston_ke = 0.5 * m * np.sum(sample.region == REGION_PISTON) * 150.0**2
    print(
        f"\n  pzt_mini, {law}: unaccounted / input {u.min():+.4g} (at {t[u.argmin()]:.2f} ns)"
        f" .. {u.max():+.4g} (at {t[u.argmax()]:.2f} ns), end {u[-1]:+.4g};"
        f" piston 1/2 M v^2 / input {piston_ke / put_in:.3g}"
    )
    assert 0.03 * put_in < piston_ke  # the bug above would show
    low, high = ENERGY_ROWS[law]
    k = int(np.argmax((u < low) | (u > high)))
    assert np.all((low < u) & (u < high)), f"unaccounted / input = {u[k]:.4g} at {t[k]:.2f} ns"


#: Relative tolerances of the golden, as in test_run.py: five runs of the mini scene that
#: differ only in rounding (run.chunk_steps = 7, 50, 200, 999 regroup the fused half
#: kicks) agree to 2e-11 and to the bond; room is left for another compiler or CPU.
TOLERANCE = {
    "broken_bonds": 0.002,
    "broken_gb_bonds": 0.002,
    "kinetic_energy_j": 1e-6,
    "elastic_energy_j": 1e-5,
    "dissipated_energy_j": 1e-6,
    "work_done_j": 1e-9,
}
REAR_VELOCITY_ABS = 1e-3  # m/s, of a rear surface moving at ~9 m/s
#: the momentum at the end is what is left of a pulse the dashpot absorbed (~3 % of the
#: peak): compared to 1e-6 of the peak, not relative to itself
MOMENTUM_OF_PEAK = 1e-6


def regression_figures(out: Path, info: dict) -> dict:
    rows = rows_of(out)
    last = rows[-1]
    keys = (*TOLERANCE, "momentum_x_kg_m_s", "rear_velocity_m_s")
    return {
        "step": info["step"],
        "peak_momentum_x_kg_m_s": max(abs(r["momentum_x_kg_m_s"]) for r in rows),
        **{k: last[k] for k in keys},
    }


def test_pzt_mini_regression_run(reference):
    """The reference run against tests/cli/golden/pzt_mini_regression.json. With
    LSMSHOCK_WRITE_GOLDEN set the file is rewritten from this run (after the checks
    above it that do not read it) and the test is skipped: it compares nothing then."""
    out, _, info = reference
    got = regression_figures(out, info)
    if os.environ.get("LSMSHOCK_WRITE_GOLDEN"):
        GOLDEN.write_text(json.dumps(got, indent=2) + "\n")
        pytest.skip(f"wrote {GOLDEN.name}; rerun without LSMSHOCK_WRITE_GOLDEN to compare")
    want = json.loads(GOLDEN.read_text())
    assert got["step"] == want["step"]
    for key, rel in TOLERANCE.items():
        assert got[key] == pytest.approx(want[key], rel=rel), key
    peak = want["peak_momentum_x_kg_m_s"]
    assert got["peak_momentum_x_kg_m_s"] == pytest.approx(peak, rel=1e-6)
    assert abs(got["momentum_x_kg_m_s"] - want["momentum_x_kg_m_s"]) < MOMENTUM_OF_PEAK * peak
    assert abs(got["rear_velocity_m_s"] - want["rear_velocity_m_s"]) < REAR_VELOCITY_ABS

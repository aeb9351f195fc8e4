"""``lsmshock sweep``: the grid on the local executor, the manifest, the comparison and
the aggregate over seeds, skip / resume / retry, Ctrl-C and bitwise resume, the dask and
Slurm executors, and the refusals (bad axes, another sweep's directory, a locked one).

Every run is configs/small.toml cut to a 60 x 40 µm sample and 40 ns, 1 thread a point
(about 2 minutes in all on 2 cores); the tests that run points are marked slow, the
refusals are not.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.config import load_config

ROOT = Path(__file__).resolve().parents[2]
SMALL = str(ROOT / "configs" / "small.toml")
CUT = [
    "--set", "run.duration_s=4e-8",
    "--set", "output.frame_interval_s=1e-8",
    "--set", "lattice.length_m=60e-6",
    "--set", "lattice.width_m=40e-6",
    "--set", "voids.tolerance=0.02",
]  # fmt: skip
GRID = ["--grid", "voids.porosity=0.05,0.093", "--grid", "seed=1,2"]
runner = CliRunner()
SLOW = pytest.mark.slow  # runs sweep points (real scenes, a few seconds each)


def sweep_args(out: Path, *extra: str) -> list[str]:
    return ["sweep", SMALL, *CUT, *GRID, "--out", str(out), *extra]


def lsmshock(*args: str, **kw) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "lsmshock.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)


def manifest(d: Path) -> list[dict]:
    with (d / "manifest.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def hashes(d: Path) -> dict[str, str]:
    out = {}
    for row in manifest(d):
        info = json.loads((d / row["run_dir"] / "run.json").read_text())
        out[row["run_dir"]] = info["state_sha256"]
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 2 x 2 grid, uninterrupted, 2 points at a time of 1 thread, analysed."""
    out = tmp_path_factory.mktemp("sweep") / "ref"
    args = sweep_args(out, "--jobs", "2", "--threads", "1", "--analyze", "--no-figures")
    r = lsmshock(*args)
    assert r.returncode == 0, r.stderr
    return out, r


@SLOW
def test_grid_manifest_points_and_progress(reference):
    out, r = reference
    rows = manifest(out)
    assert [int(x["index"]) for x in rows] == [0, 1, 2, 3]
    assert list(rows[0]) == [
        "index", "run_dir", "voids.porosity", "seed",
        "status", "wall_s", "exit_code", "attempts", "threads",
    ]  # fmt: skip
    combos = {(float(x["voids.porosity"]), int(x["seed"])) for x in rows}
    assert combos == {(0.05, 1), (0.05, 2), (0.093, 1), (0.093, 2)}
    for x in rows:
        assert x["status"] == "completed" and x["exit_code"] == "0" and x["threads"] == "1"
        assert float(x["wall_s"]) > 0
        assert x["run_dir"] == f"voids.porosity={x['voids.porosity']},seed={x['seed']}"
        cfg = load_config(out / x["run_dir"] / "config.toml")
        assert cfg.seed == int(x["seed"]) and cfg.voids.porosity == float(x["voids.porosity"])
        assert cfg.run.duration_s == 4e-8 and cfg.lattice.length_m == 60e-6
    assert len(set(hashes(out).values())) == 4  # four different samples
    starts = [ln for ln in r.stderr.splitlines() if "] start " in ln]
    ends = [ln for ln in r.stderr.splitlines() if "] end " in ln]
    assert len(starts) == 4 and len(ends) == 4
    assert all("completed in" in ln and "ETA" in ln for ln in ends)
    assert "4/4 done" in ends[-1]


@SLOW
def test_comparison_and_the_aggregate_over_seeds(reference):
    out, _ = reference
    table = pd.read_csv(out / "comparison" / "comparison.csv")
    assert list(table.columns[:4]) == ["index", "run_dir", "voids.porosity", "seed"]
    for col in ("shielded_length_m", "mean_damage", "n_collapsed", "waves.peak_stress_pa"):
        assert col in table.columns
    assert len(table) == 4
    for _, row in table.iterrows():  # the table holds each run's own summary
        summary = json.loads((out / row["run_dir"] / "analysis" / "summary.json").read_text())
        assert row["mean_damage"] == pytest.approx(summary["mean_damage"], rel=1e-8)
        assert row["broken_bonds"] == summary["broken_bonds"]
    agg = pd.read_csv(out / "comparison" / "aggregate.csv")
    assert sorted(agg["voids.porosity"]) == [0.05, 0.093] and list(agg["n"]) == [2, 2]
    for _, a in agg.iterrows():
        part = table[table["voids.porosity"] == a["voids.porosity"]]
        assert sorted(str(a["seed_values"]).split()) == ["1", "2"]
        for fig in ("mean_damage", "broken_bonds", "waves.peak_stress_pa"):
            assert a[f"{fig}_mean"] == pytest.approx(part[fig].mean(), rel=1e-8)
            assert a[f"{fig}_std"] == pytest.approx(part[fig].std(), rel=1e-6)
            assert a[f"{fig}_min"] == part[fig].min() and a[f"{fig}_max"] == part[fig].max()


@SLOW
def test_the_same_command_again_skips_every_point(reference):
    out, _ = reference
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*/run.json")}
    r = lsmshock(*sweep_args(out, "--jobs", "2", "--threads", "1"))
    assert r.returncode == 0, r.stderr
    assert "to run 0" in r.stderr and "4 completed before" in r.stderr
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/run.json")} == stamps


@SLOW
def test_sweep_file_form_is_the_same_sweep(reference, tmp_path):
    out, _ = reference
    sets = "\n".join(f'"{s.split("=")[0]}" = {s.split("=")[1]}' for s in CUT[1::2])
    text = (
        f"[sweep]\nconfig = {json.dumps(SMALL)}\nout = {json.dumps(str(out))}\n"
        f"[sweep.set]\n{sets}\n[sweep.grid]\nvoids.porosity = [0.05, 0.093]\nseed = [1, 2]\n"
    )
    (tmp_path / "study.toml").write_text(text)
    r = lsmshock("sweep", str(tmp_path / "study.toml"), "--threads", "1", "--jobs", "1")
    assert r.returncode == 0, r.stderr
    assert "to run 0" in r.stderr  # the file describes the sweep that made DIR


@SLOW
def test_another_sweep_in_the_directory_is_refused(reference):
    out, _ = reference
    args = ["sweep", SMALL, *CUT, "--set", "run.duration_s=2e-8", "--out", str(out)]
    r = runner.invoke(app, [*args, "--grid", "voids.porosity=0.05,0.12", "--grid", "seed=1,2"])
    assert r.exit_code == 2
    assert "run.duration_s: 4e-08 there, 2e-08 now" in r.output
    assert "--grid voids.porosity: 0.05,0.093 there, 0.05,0.12 now" in r.output
    r = runner.invoke(app, ["sweep", SMALL, *CUT, "--grid", "seed=1,2", "--out", str(out)])
    assert r.exit_code == 2 and "--grid keys: voids.porosity, seed there, seed now" in r.output


@SLOW
def test_a_directory_in_use_is_refused(reference):
    from lsmshock.sweep.manifest import flock

    out, _ = reference
    with flock(out / ".sweep.lock") as got:
        assert got
        r = runner.invoke(app, sweep_args(out, "--threads", "1"))
    assert r.exit_code == 2 and "in use by another sweep" in r.output


@pytest.mark.parametrize(
    ("axis", "key", "words"),
    [
        (["--grid", "voids.porosty=0.05,0.1"], "voids.porosty", "unknown key"),
        (["--grid", "voids.porosity="], "voids.porosity", "no values"),
        (["--grid", "voids.porosity=0.05,abc"], "voids.porosity", "expected a number"),
        (["--grid", "seed=1,2.5"], "seed", "expected an integer"),
        (["--grid", "seed=1,1"], "seed", "given twice"),
        (["--zip", "seed=1,2", "--zip", "voids.porosity=0.05"], "seed", "as many values"),
        (["--zip", "seed=1,1", "--zip", "voids.porosity=0.05,0.05"], "seed", "given twice"),
        (["--grid", "material.shear_modulus_pa=104e9,50e9"], "material.shear_modulus_pa", "nu"),
        (["--grid", "voids.tolerance=0.01,0.02"], "voids.tolerance", "both swept and fixed"),
    ],
)
def test_bad_axes_exit_2_naming_the_key_before_any_run(tmp_path, axis, key, words):
    out = tmp_path / "never"
    r = runner.invoke(app, ["sweep", SMALL, *CUT, *axis, "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert f"{key}: " in r.output and words in r.output
    assert not out.exists()


@pytest.mark.parametrize(
    "path", sorted((ROOT / "configs" / "sweeps").glob("*.toml")), ids=lambda p: p.stem
)
def test_every_shipped_sweep_file_builds_its_points(tmp_path, path):
    """The sweep files under configs/sweeps/ (the porosity series, the two laws) are valid:
    every point's config is built and listed (exit 0), nothing is written."""
    out = tmp_path / "never"
    r = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--dry-run"])
    assert r.exit_code == 0, r.output
    assert r.output.count(str(out)) >= 9 and not out.exists()


def test_a_zip_key_may_repeat_a_value_where_the_points_differ(tmp_path):
    """--zip points are tuples: one law at several porosities, another at one (the
    two-law study of docs/rotational-law.md) repeats values of each key, not a point."""
    zips = ["--zip", "model.law=rotational,rotational,seed", "--zip", "seed=1,2,2"]
    r = runner.invoke(app, ["sweep", SMALL, *CUT, *zips, "--out", str(tmp_path / "z"), "--dry-run"])
    assert r.exit_code == 0, r.output
    for name in (
        "model.law=rotational,seed=1",
        "model.law=rotational,seed=2",
        "model.law=seed,seed=2",
    ):
        assert name in r.output


def test_the_budget_refuses_more_threads_than_cpus(tmp_path):
    from lsmshock.threads import available_cpus

    n = available_cpus()  # 1 thread a point: valid whatever NUMBA_NUM_THREADS says
    r = runner.invoke(app, [*sweep_args(tmp_path / "x"), "--jobs", str(n + 1), "--threads", "1"])
    assert r.exit_code == 2 and "--force" in r.output and not (tmp_path / "x").exists()
    forced = [*sweep_args(tmp_path / "y"), "--jobs", str(n + 1), "--threads", "1", "--force"]
    assert runner.invoke(app, [*forced, "--dry-run"]).exit_code == 0


def test_a_remote_scheduler_is_not_bound_by_this_machines_cpus(tmp_path):
    """The workers of a remote dask cluster run the points: --threads above this
    machine's CPUs (a login node) is theirs to allow, not this machine's."""
    from lsmshock.threads import max_threads

    many = str(max_threads() + 3)
    remote = ["--executor", "dask", "--scheduler", "tcp://10.0.0.5:8786", "--threads", many]
    r = runner.invoke(app, [*sweep_args(tmp_path / "x"), *remote, "--dry-run"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, [*sweep_args(tmp_path / "y"), "--threads", many, "--dry-run"])
    assert r.exit_code == 2 and "--threads" in r.output  # here, the local executor refuses


@SLOW
def test_interrupted_sweep_resumes_to_the_same_states(reference, tmp_path):
    ref, _ = reference
    out = tmp_path / "cut"
    cmd = [sys.executable, "-m", "lsmshock.cli", *sweep_args(out, "--jobs", "2", "--threads", "1")]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # a point is stepping: its first checkpoint is out
        if any("particles," in p.read_text() for p in out.glob("*/log.txt")):
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    statuses = [r["status"] for r in manifest(out)]
    assert "interrupted" in statuses and "pending" in statuses, statuses  # 2 never started
    infos = [json.loads(p.read_text()) for p in out.glob("*/run.json")]
    assert any(i["status"] == "interrupted" and 0 < i["step"] < i["steps_total"] for i in infos)
    assert "stopping: SIGINT sent" in err
    r = lsmshock(*sweep_args(out, "--jobs", "2", "--threads", "1"))
    assert r.returncode == 0, r.stderr
    assert "resume" in r.stderr
    assert any("resumed at step" in p.read_text() for p in out.glob("*/log.txt"))
    assert hashes(out) == hashes(ref)
    assert all(r["status"] == "completed" for r in manifest(out))


@SLOW
def test_failed_points_are_retried_only_when_asked(tmp_path):
    """One random placement cannot reach the porosity (exit 2); the point beside it
    completes all the same; only --retry-failed runs the failed one again."""
    out = tmp_path / "fail"
    args = ["sweep", SMALL, *CUT, "--grid", "voids.max_attempts=1,1000000", "--out", str(out)]
    r = lsmshock(*args, "--jobs", "2", "--threads", "1")
    assert r.returncode == 1, r.stderr
    rows = manifest(out)
    assert [(x["status"], x["exit_code"], x["attempts"]) for x in rows] == [
        ("failed", "2", "1"),
        ("completed", "0", "1"),
    ]
    r = lsmshock(*args, "--threads", "1")
    assert r.returncode == 1 and "to run 0" in r.stderr
    r = lsmshock(*args, "--threads", "1", "--retry-failed")
    assert r.returncode == 1 and "1 retry" in r.stderr
    assert [x["attempts"] for x in manifest(out)] == ["2", "1"]


@SLOW
def test_dask_executor_on_a_local_cluster(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    ref, _ = reference
    out = tmp_path / "dask"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
        dashboard_address=None,
    ) as cluster:  # fmt: skip
        args = ["sweep", SMALL, *CUT, "--set", "voids.porosity=0.05", "--grid", "seed=1,2"]
        extra = ["--executor", "dask", "--scheduler", cluster.scheduler_address]
        r = lsmshock(*args, "--out", str(out), *extra, "--threads", "1")
    assert r.returncode == 0, r.stderr
    assert cluster.scheduler_address in r.stderr
    assert [x["status"] for x in manifest(out)] == ["completed", "completed"]
    mine, theirs = hashes(out), hashes(ref)  # the same points as the local sweep's
    assert mine["seed=1"] == theirs["voids.porosity=0.05,seed=1"]
    assert mine["seed=2"] == theirs["voids.porosity=0.05,seed=2"]


@SLOW
def test_slurm_script_body_runs_two_array_tasks(reference, tmp_path):
    ref, _ = reference
    out = tmp_path / "slurm"
    args = ["sweep", SMALL, *CUT, "--set", "voids.porosity=0.093", "--grid", "seed=1,2,3"]
    opts = ["--partition", "short", "--time", "00:20:00", "--max-running", "2"]
    r = lsmshock(*args, "--out", str(out), "--executor", "slurm", *opts, "--no-submit")
    assert r.returncode == 0, r.stderr
    script = (out / "sweep.sbatch").read_text()
    for line in ("#SBATCH --array=0-2%2", "#SBATCH --partition=short", "#SBATCH --time=00:20:00"):
        assert line in script
    assert "#SBATCH --cpus-per-task=1" in script and "sbatch " in r.stderr
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_")}
    tasks = [  # two array tasks at once, as Slurm runs them: one manifest, two writers
        subprocess.Popen(
            ["bash", str(out / "sweep.sbatch")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, env={**env, "SLURM_ARRAY_TASK_ID": task, "SLURM_CPUS_PER_TASK": "1"},
        )
        for task in ("0", "1")
    ]  # fmt: skip
    for task in tasks:
        log, _ = task.communicate(timeout=300)
        assert task.returncode == 0, log
    rows = manifest(out)
    assert [x["status"] for x in rows] == ["completed", "completed", "pending"]
    theirs = hashes(ref)
    for row in rows[:2]:
        info = json.loads((out / row["run_dir"] / "run.json").read_text())
        assert info["state_sha256"] == theirs[f"voids.porosity=0.093,seed={row['seed']}"]
    r = lsmshock(*args, "--out", str(out), "--executor", "slurm", "--no-submit")
    assert "--array=2" in (out / "sweep.sbatch").read_text() and "1 fresh" in r.stderr


@SLOW
def test_comparison_figures_after_the_runs(reference):
    out, _ = reference
    r = lsmshock("sweep-analyze", str(out))
    assert r.returncode == 0, r.stderr
    assert "voids.porosity=0.05: shielded length" in r.stdout
    for name in ("aggregate.png", "comparison.png", "collapse_ratio.png"):
        assert (out / "comparison" / name).stat().st_size > 10_000, name


def test_names_arrays_and_axes():
    from lsmshock.sweep.parse import split_values
    from lsmshock.sweep.slurm import array_spec
    from lsmshock.sweep.spec import run_dir_name

    assert split_values('0.1, [1, 2], "a,b", {x = 1, y = 2}') == [
        "0.1", "[1, 2]", '"a,b"', "{x = 1, y = 2}"
    ]  # fmt: skip
    assert run_dir_name({"loading.kind": "a b/c", "seed": 2}) == "loading.kind=a_b_c,seed=2"
    assert len(run_dir_name({"k": "x" * 300})) <= 120
    assert array_spec([0, 1, 2, 5, 7, 8], 3) == "0-2,5,7-8%3"

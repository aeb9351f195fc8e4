"""Driving a sweep: its directory and lock, what to run, the executor, the comparison.

:func:`drive` is ``lsmshock sweep`` after the arguments are parsed and every point's
config is validated: it refuses a directory made by another sweep (naming the
difference) or in use by one, stores the sweep, brings the manifest in line with the
run directories, runs what is left and, with ``analyze``, writes DIR/comparison/.
"""

from __future__ import annotations

import math
import subprocess
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from lsmshock.sweep.manifest import FAILED, Manifest, flock, holder, reconcile
from lsmshock.sweep.progress import Progress
from lsmshock.sweep.spec import Sweep, differences


def _refusal(target: Path, sweep: Sweep) -> str | None:
    """Why ``sweep`` may not run in ``target`` (None: it may)."""
    if target.exists() and not target.is_dir():
        return f"{target} exists and is not a directory"
    if not (target / "sweep.json").is_file():
        if target.is_dir() and any(p.name != ".sweep.lock" for p in target.iterdir()):
            return f"{target} holds files but no sweep.json: not a sweep directory"
        return None
    diff = differences(Sweep.load(target), sweep)
    if diff:
        lines = "\n".join(f"  {d}" for d in diff)
        return (
            f"{target} was made by another sweep; this command differs in:\n{lines}\n"
            "(give another --out, or the command that made it)"
        )
    return None


def _slots(executor: str, scheduler: str | None, jobs: int, n: int) -> str:
    if executor == "slurm" or (executor == "dask" and scheduler):
        return ", as many at a time as the cluster gives"
    return f", {min(jobs, max(n, 1))} at a time"


def exit_code(rows: list[dict]) -> int:
    """0 every point completed, 1 one failed (or is not done), 3 one blew up."""
    statuses = {r["status"] for r in rows}
    if statuses == {"completed"}:
        return 0
    if "failed" in statuses:
        return 1
    return 3 if "blowup" in statuses else 1


def drive(
    target: Path,
    sweep: Sweep,
    *,
    executor: str,
    jobs: int,
    threads: int,
    scheduler: str | None = None,
    slurm: dict | None = None,
    sbatch_args: list[str] | None = None,
    submit: bool = True,
    retry_failed: bool = False,
    analyze: bool = False,
    figures: bool = True,
    seed_key: str = "seed",
    say: Callable[[str], None] = print,
    echo: Callable[[str], None] = print,
) -> int:
    """Run the sweep in ``target`` (see the module); the exit code of ``lsmshock sweep``."""
    why = _refusal(target, sweep)
    if why is not None:
        say(f"error: {why}")
        return 2
    target.mkdir(parents=True, exist_ok=True)
    with flock(target / ".sweep.lock", blocking=False) as got:
        if not got:
            pid = holder(target / ".sweep.lock")
            say(f"error: {target} is in use by another sweep (process {pid})")
            return 2
        why = _refusal(target, sweep)  # again, under the lock
        if why is not None:
            say(f"error: {why}")
            return 2
        if not (target / "sweep.json").is_file():
            sweep.save(target)
        manifest = Manifest(target, sweep)
        manifest.create()
        todo = reconcile(manifest, retry_failed)
        rows = manifest.rows()
        queued = {i for i, _ in todo}
        before = Counter(r["status"] for r in rows if int(r["index"]) not in queued)
        kinds = Counter(a for _, a in todo)
        say(
            f"{target}: {len(rows)} point(s); to run {len(todo)} "
            f"({', '.join(f'{n} {a}' for a, n in kinds.items()) or 'none'}); "
            f"{', '.join(f'{n} {s}' for s, n in before.items()) or 'none'} before; "
            f"{executor}, {threads} thread(s) a point"
            + _slots(executor, scheduler, jobs, len(todo))
        )
        flags = (["--retry-failed"] if retry_failed else []) + (["--analyze"] if analyze else [])
        flags += [] if figures else ["--no-figures"]
        if executor == "slurm" and todo:
            return _slurm(
                target, todo, threads, flags, slurm or {}, sbatch_args or [], submit, analyze, say
            )
        if todo:
            done_before = Counter(
                {s: n for s, n in before.items() if s == "completed" or s in FAILED}
            )
            progress = Progress(len(rows), len(todo), jobs, done_before, write=say)
            flags = ["--threads", str(threads), *flags]
            if executor == "dask":
                from lsmshock.sweep.executors import run_dask

                try:
                    stopped = run_dask(target, sweep, todo, scheduler, jobs, flags, progress)
                except (OSError, TimeoutError) as exc:
                    say(f"error: dask scheduler {scheduler or '(local)'}: {exc}")
                    return 2
            else:
                from lsmshock.sweep.executors import run_local

                stopped = run_local(target, sweep, todo, jobs, flags, progress)
            if stopped:
                say(f"{target}: interrupted; the same command resumes it")
                return 130
        rows = manifest.rows()
        now = Counter(r["status"] for r in rows)
        say(f"{target}: {', '.join(f'{n} {s}' for s, n in now.items())}")
        if analyze:
            compare(target, figures=figures, seed_key=seed_key, say=say, echo=echo)
        return exit_code(rows)


def _slurm(target, todo, threads, flags, options, extra, submit, analyze, say) -> int:
    from lsmshock.sweep import slurm

    scripts = slurm.write_scripts(
        target, [i for i, _ in todo], threads, flags, options, extra, analyze
    )
    ids = None
    if submit:
        try:
            ids = slurm.submit(scripts)
        except subprocess.CalledProcessError as exc:
            say(f"error: sbatch refused {scripts[0]}: {exc.stderr.strip()}")
            return 1
    if ids:
        after = f"; the comparison is job {ids[1]}, after it" if len(ids) > 1 else ""
        say(f"submitted {scripts[0]} as job {ids[0]} ({len(todo)} task(s)){after}")
        return 0
    how = f"sbatch {scripts[0]}"
    if analyze:
        how += f", then sbatch --dependency=afterany:<its job id> {scripts[1]}"
    why = "sbatch is not on PATH" if submit else "--no-submit"
    say(f"wrote {scripts[0]} ({len(todo)} task(s)); {why}: submit with {how}")
    return 0


def compare(
    sweep_dir: Path,
    *,
    figures: bool = True,
    seed_key: str = "seed",
    say: Callable[[str], None] = print,
    echo: Callable[[str], None] = print,
) -> int:
    """DIR/comparison/ of the completed points and a line per aggregate row; 1 when no
    point has completed."""
    from lsmshock.sweep.aggregate import write_comparison

    sweep = Sweep.load(sweep_dir)
    res = write_comparison(sweep_dir, sweep, figures=figures, seed_key=seed_key, say=say)
    if res is None:
        say(f"{sweep_dir}: no completed point to compare")
        return 1
    table, agg = res
    echo(f"{sweep_dir / 'comparison'}: {len(table)} point(s), {len(agg)} aggregate row(s)")
    keys = [k for k in sweep.keys if k in agg.columns]
    for _, r in agg.iterrows():
        where = ",".join(f"{k}={r[k]}" for k in keys) or "all"
        echo(
            f"  {where}: shielded length {_pm(r, 'shielded_length_m', 1e3, '.3f')} mm, "
            f"mean damage {_pm(r, 'mean_damage', 1, '.3f')}, collapsed voids "
            f"{_pm(r, 'n_collapsed', 1, '.1f')} (n = {r['n']})"
        )
    return 0


def _pm(row, col: str, factor: float, fmt: str) -> str:
    m, s = row.get(f"{col}_mean", math.nan), row.get(f"{col}_std", math.nan)
    m, s = float(m) * factor, float(s) * factor
    return f"{m:{fmt}}" + ("" if math.isnan(s) else f" ± {s:{fmt}}")

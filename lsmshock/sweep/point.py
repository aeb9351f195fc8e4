"""One point of a sweep, run in this process: ``lsmshock sweep-point DIR --index I``.

Every executor runs this in a subprocess of its own (a Slurm array task runs it as the
task), so points are isolated from each other and a SIGINT / SIGTERM sent to the
process reaches the run, which checkpoints and stops (exit 130).

Steps: take the point's lock (another process running it: exit :data:`EXIT_BUSY`);
decide with :func:`~lsmshock.sweep.manifest.plan` (skip a completed point; resume an
interrupted one from its checkpoint, bitwise as ``run --resume``; a failed one only with
``retry_failed``, from nothing); mark the row running; run ``lsmshock run DIR/base.toml
--set <the point's values> --out DIR/<run_dir>`` through the CLI itself, in this
process; optionally analyse the completed run; write the row's final status.
"""

from __future__ import annotations

import shutil
import sys
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from lsmshock.sweep.manifest import Manifest, flock, plan, point_lock, status_of_exit
from lsmshock.sweep.spec import Sweep

EXIT_BUSY = 75  # EX_TEMPFAIL: another process holds the point


def run_args(sweep_dir: Path, sweep: Sweep, index: int, threads: int, resume: bool) -> list[str]:
    """The ``lsmshock run`` arguments of point ``index``."""
    p = sweep.points[index]
    args = ["run", str(sweep_dir / "base.toml")]
    for o in p.overrides():
        args += ["--set", o]
    args += ["--out", str(sweep_dir / p.run_dir), "--threads", str(threads)]
    return args + (["--resume"] if resume else [])


def invoke_cli(args: list[str]) -> int:
    """Run an ``lsmshock`` command in this process; its exit code (1 on an exception,
    whose traceback goes to stderr)."""
    from typer.main import get_command

    from lsmshock.cli import app

    try:
        rc = get_command(app).main(args, prog_name="lsmshock", standalone_mode=False)
    except KeyboardInterrupt:
        return 130
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 1
    except Exception:
        traceback.print_exc()
        return 1
    return rc if isinstance(rc, int) else 0


def run_point(
    sweep_dir: Path,
    index: int,
    *,
    threads: int,
    retry_failed: bool = False,
    analyze: bool = False,
    figures: bool = True,
    say: Callable[[str], None] = lambda m: print(m, file=sys.stderr, flush=True),
) -> int:
    """Run point ``index`` of the sweep in ``sweep_dir`` (see the module); the exit code:
    the run's (0, 2, 3, 130, 1), 0 for a point skipped, EXIT_BUSY."""
    sweep = Sweep.load(sweep_dir)
    if not 0 <= index < len(sweep.points):
        say(f"error: --index {index}: the sweep has points 0 to {len(sweep.points) - 1}")
        return 2
    point = sweep.points[index]
    manifest = Manifest(sweep_dir, sweep)
    manifest.create()
    run_dir = sweep_dir / point.run_dir
    with flock(point_lock(sweep_dir, index), blocking=False) as got:
        if not got:
            say(f"{point.run_dir}: another process is running this point")
            return EXIT_BUSY
        row = manifest.rows()[index]
        action = plan(run_dir, row["status"], retry_failed)
        if action in ("skip", "skip-failed"):
            again = " (--retry-failed runs it again)" if action == "skip-failed" else ""
            say(f"{point.run_dir}: {row['status']} before; skipped{again}")
            return 0
        say(f"{point.run_dir}: {action} ({threads} thread(s))")
        t0 = time.perf_counter()
        attempts = int(row["attempts"] or 0) + 1
        start = {"status": "running", "attempts": attempts, "threads": threads}
        manifest.update({index: {**start, "wall_s": "", "exit_code": ""}})
        rc, status = 1, "failed"
        try:
            if action in ("fresh", "retry") and run_dir.exists():
                shutil.rmtree(run_dir)
            rc = invoke_cli(run_args(sweep_dir, sweep, index, threads, action == "resume"))
            status = status_of_exit(rc)
            if status == "completed" and analyze:
                _analyze(run_dir, figures, say)
        except KeyboardInterrupt:  # before the run's own handler, or after it
            rc, status = 130, "interrupted"
            raise
        finally:
            wall = time.perf_counter() - t0
            manifest.update({index: {"status": status, "wall_s": f"{wall:.2f}", "exit_code": rc}})
        say(f"{point.run_dir}: {status} (exit {rc}) in {wall:.1f} s")
        return rc


def _analyze(run_dir: Path, figures: bool, say) -> None:
    """``lsmshock analyze`` of the completed run; a failure is reported (the comparison
    tries again), an interrupt stops here."""
    from lsmshock.workflows.analyze import analyze_run

    try:
        analyze_run(run_dir, figures=figures, say=say)
    except KeyboardInterrupt:
        say(f"{run_dir}: analysis interrupted")
    except Exception as exc:  # the run is complete; its analysis is retried later
        say(f"{run_dir}: analysis failed: {type(exc).__name__}: {exc}")

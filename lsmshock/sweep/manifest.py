"""DIR/manifest.csv, the sweep's table of points, and the locks that guard DIR.

Columns: ``index``, ``run_dir`` (relative to DIR), one column per swept key, ``status``
(pending / running / completed / failed / blowup / interrupted), ``wall_s`` (the last
attempt, sample build and analysis included), ``exit_code`` (of the last attempt's
``lsmshock run``), ``attempts``, ``threads``.

Several processes write it (the local driver, Slurm array tasks, dask workers), so every
change is a read-modify-write under an exclusive ``flock`` on DIR/.manifest.lock, and the
file is replaced atomically (temp file + ``os.replace``): a reader never sees half a table.

Locks (``flock``, released when the process ends, however it ends):

- DIR/.sweep.lock: held by the command that drives the sweep, so two sweeps never run
  in one DIR at a time;
- DIR/.locks/<index>.lock: held by the process running that point, so no two processes
  ever write the same run directory (a Slurm array and a local sweep on one DIR included).
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import json
import os
from collections.abc import Iterator
from pathlib import Path

from lsmshock.sweep.spec import Sweep, label

STATUSES = ("pending", "running", "completed", "failed", "blowup", "interrupted")
FAILED = ("failed", "blowup")
TAIL = ("status", "wall_s", "exit_code", "attempts", "threads")
EXIT_STATUS = {0: "completed", 3: "blowup", 130: "interrupted"}


def status_of_exit(code: int) -> str:
    """The point status an exit code of ``lsmshock run`` means."""
    return EXIT_STATUS.get(code, "failed")


@contextlib.contextmanager
def flock(path: Path, blocking: bool = True) -> Iterator[bool]:
    """An exclusive lock on ``path`` (created); yields False when ``blocking`` is off and
    another process holds it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        try:
            yield True
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def holder(path: Path) -> str:
    """The pid written into a lock file ('?' when unknown)."""
    try:
        return path.read_text().strip() or "?"
    except OSError:
        return "?"


def point_lock(sweep_dir: Path, index: int) -> Path:
    return sweep_dir / ".locks" / f"{index}.lock"


def point_busy(sweep_dir: Path, index: int) -> bool:
    """Whether another process holds the point's lock (is running it now)."""
    with flock(point_lock(sweep_dir, index), blocking=False) as got:
        return not got


class Manifest:
    """DIR/manifest.csv of ``sweep`` (see the module)."""

    def __init__(self, sweep_dir: Path, sweep: Sweep):
        self.dir = sweep_dir
        self.path = sweep_dir / "manifest.csv"
        self.lock = sweep_dir / ".manifest.lock"
        self.sweep = sweep
        self.columns = ["index", "run_dir", *sweep.keys, *TAIL]

    def create(self) -> None:
        """Write the table with every point pending, unless it exists."""
        with flock(self.lock):
            if not self.path.is_file():
                self._write([self._fresh_row(p) for p in self.sweep.points])

    def rows(self) -> list[dict]:
        with self.path.open(newline="", encoding="utf-8") as fh:
            return list(csv.DictReader(fh))

    def update(self, changes: dict[int, dict]) -> list[dict]:
        """Apply {index: {column: value}} under the lock; returns the new rows."""
        with flock(self.lock):
            rows = self.rows()
            for i, fields in changes.items():
                rows[i].update({k: "" if v is None else str(v) for k, v in fields.items()})
            self._write(rows)
            return rows

    def _fresh_row(self, p) -> dict:
        row = {"index": p.index, "run_dir": p.run_dir}
        row.update({k: label(v) for k, v in p.values.items()})
        row.update({"status": "pending", "wall_s": "", "exit_code": "", "attempts": 0})
        row["threads"] = ""
        return row

    def _write(self, rows: list[dict]) -> None:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.columns, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        tmp.write_text(buf.getvalue(), encoding="utf-8")
        os.replace(tmp, self.path)


def run_status(run_dir: Path) -> str | None:
    """The status in the run directory's run.json, or None without one."""
    try:
        return json.loads((run_dir / "run.json").read_text(encoding="utf-8")).get("status")
    except (OSError, ValueError):
        return None


def plan(run_dir: Path, row_status: str, retry_failed: bool) -> str:
    """What to do with a point now:

    - ``skip``: its run completed;
    - ``retry`` (with ``retry_failed``) or ``skip-failed``: it failed or blew up; a retry
      starts it again from nothing;
    - ``resume``: it stopped with a checkpoint (interrupted, or its process died);
    - ``fresh``: it never got as far as a checkpoint (what is there is removed).
    """
    status = run_status(run_dir)
    if status == "completed":
        return "skip"
    if status in FAILED or row_status in FAILED:
        return "retry" if retry_failed else "skip-failed"
    if all((run_dir / f).is_file() for f in ("checkpoint.npz", "config.toml", "run.json")):
        return "resume"
    return "fresh"


def reconcile(manifest: Manifest, retry_failed: bool) -> list[tuple[int, str]]:
    """Bring the manifest in line with the run directories (a row left ``running`` by a
    process that died, a run completed while the table was not told) and return
    [(index, action)] of the points to run now: fresh, resume or retry. A point another
    process is running is left alone."""
    changes, todo = {}, []
    for row in manifest.rows():
        i = int(row["index"])
        if point_busy(manifest.dir, i):
            continue
        run_dir = manifest.dir / row["run_dir"]
        action = plan(run_dir, row["status"], retry_failed)
        now = {
            "skip": "completed",
            "skip-failed": run_status(run_dir) if run_status(run_dir) in FAILED else None,
            "resume": "interrupted",
            "retry": None,
            "fresh": "pending",
        }[action] or row["status"]
        if now != row["status"]:
            changes[i] = {"status": now}
        if action in ("fresh", "resume", "retry"):
            todo.append((i, action))
    if changes:
        manifest.update(changes)
    return todo

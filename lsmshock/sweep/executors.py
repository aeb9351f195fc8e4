"""Where the points run: a local pool of subprocesses, or a dask.distributed cluster.

Either way a point is the subprocess ``python -m lsmshock.cli sweep-point DIR --index I
--threads T`` (``lsmshock.sweep.point``), in a process group of its own, its output in
DIR/logs/<run_dir>.log; the point writes its own manifest row.

- :func:`run_local`: at most J points at a time on this machine. SIGINT / SIGTERM to
  the sweep is forwarded as SIGINT to every running point, which checkpoints and stops
  (exit 130, manifest ``interrupted``); no new point starts; the sweep waits for them.
- :func:`run_dask`: every point a task (:func:`dask_point`) on a running scheduler
  (``--scheduler ADDRESS``) or on a LocalCluster started here (one worker, J threads,
  in this process). The task runs the same subprocess on its worker, so DIR must be on
  a file system the workers share, with lsmshock installed where they run. Ctrl-C
  cancels the tasks not started; on the LocalCluster the running points get SIGINT as
  above, on a remote cluster they run to their end.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
import uuid
from collections import deque
from pathlib import Path

from lsmshock.sweep.manifest import Manifest, status_of_exit
from lsmshock.sweep.point import EXIT_BUSY
from lsmshock.sweep.progress import Progress
from lsmshock.sweep.spec import Sweep

_CHILDREN: set[subprocess.Popen] = set()  # points running from this process
_LOCK = threading.Lock()


def point_command(sweep_dir: Path, index: int, flags: list[str]) -> list[str]:
    """The command line of one point (``flags``: --threads T, --retry-failed, ...)."""
    cmd = [sys.executable, "-m", "lsmshock.cli", "sweep-point", str(sweep_dir)]
    return [*cmd, "--index", str(index), *flags]


def launch(cmd: list[str], log: Path) -> subprocess.Popen:
    """Start a point, its stdout and stderr appended to ``log``."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("ab") as fh:
        fh.write(f"== {time.strftime('%Y-%m-%d %H:%M:%S')} {' '.join(cmd)}\n".encode())
        fh.flush()
        # a process group of its own (a terminal's Ctrl-C reaches it only through the
        # sweep, once), in the sweep's session: with the kernel's autogroups, the sweep's
        # points share one session's fair share of the CPUs with the machine's other users
        proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, process_group=0)
    with _LOCK:
        _CHILDREN.add(proc)
    return proc


def _reap(proc: subprocess.Popen) -> None:
    with _LOCK:
        _CHILDREN.discard(proc)


def interrupt_children(done: set[int]) -> int:
    """SIGINT to every point running from this process whose pid is not in ``done``
    (which it joins): each point gets one; how many were sent now."""
    with _LOCK:
        procs = [p for p in _CHILDREN if p.poll() is None and p.pid not in done]
    for p in procs:
        done.add(p.pid)
        try:
            p.send_signal(signal.SIGINT)
        except ProcessLookupError:
            pass
    return len(procs)


def children_alive() -> bool:
    with _LOCK:
        return any(p.poll() is None for p in _CHILDREN)


class Stop:
    """SIGINT / SIGTERM counted (``hits``) instead of raising, for the driver's loop."""

    def __enter__(self):
        self.hits = 0
        self._old = {s: signal.signal(s, self._hit) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def _hit(self, signum, frame):
        self.hits += 1

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


def settle(manifest: Manifest, index: int, rc: int) -> str:
    """The point's status after its process ended with ``rc``; a row the point left
    ``running`` (it died before writing) becomes interrupted or failed."""
    if rc == EXIT_BUSY:
        return "busy"
    row = manifest.rows()[index]
    if row["status"] != "running":
        return row["status"]
    stopped = rc in (-signal.SIGINT, -signal.SIGTERM)
    status = "interrupted" if stopped else status_of_exit(rc) if rc >= 0 else "failed"
    manifest.update({index: {"status": status, "exit_code": rc}})
    return status


def run_local(
    sweep_dir: Path,
    sweep: Sweep,
    todo: list[tuple[int, str]],
    jobs: int,
    flags: list[str],
    progress: Progress,
) -> bool:
    """Run the points of ``todo`` ([(index, action)]) J at a time; True when stopped by a
    signal (the points it reached were interrupted; the others not started)."""
    manifest = Manifest(sweep_dir, sweep)
    queue, running, signaled = deque(todo), {}, set()
    with Stop() as stop:
        while queue or running:
            while queue and len(running) < jobs and not stop.hits:
                i, action = queue.popleft()
                name = sweep.points[i].run_dir
                cmd = point_command(sweep_dir, i, flags)
                running[i] = launch(cmd, sweep_dir / "logs" / f"{name}.log")
                progress.start(name, action)
            if stop.hits and (interrupt_children(signaled) or queue):
                progress.note(
                    f"stopping: SIGINT sent to the {len(running)} running point(s), which "
                    f"checkpoint; {len(queue)} not started"
                )
                progress.waiting -= len(queue)
                queue.clear()
            for i, proc in list(running.items()):
                rc = proc.poll()
                if rc is None:
                    continue
                _reap(proc)
                del running[i]
                progress.end(sweep.points[i].run_dir, settle(manifest, i, rc))
            time.sleep(0.1)
    return stop.hits > 0


def dask_point(sweep_dir: str, index: int, flags: list[str], log: str) -> int:
    """The dask task of one point: its subprocess on the worker; the exit code."""
    proc = launch(point_command(Path(sweep_dir), index, flags), Path(log))
    try:
        return proc.wait()
    finally:
        _reap(proc)


def run_dask(
    sweep_dir: Path,
    sweep: Sweep,
    todo: list[tuple[int, str]],
    scheduler: str | None,
    jobs: int,
    flags: list[str],
    progress: Progress,
) -> bool:
    """Submit the points of ``todo`` to dask (see the module); True when stopped."""
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler:
        client = Client(scheduler, timeout="30s")
    else:
        cluster = LocalCluster(
            n_workers=1, threads_per_worker=jobs, processes=False, dashboard_address=None
        )
        client = Client(cluster)
    progress.note(f"dask: {client.scheduler.address}, {len(todo)} point(s) submitted")
    manifest, tag = Manifest(sweep_dir, sweep), uuid.uuid4().hex[:8]
    actions = dict(todo)
    futures = {}
    for i, _ in todo:
        log = str(sweep_dir / "logs" / f"{sweep.points[i].run_dir}.log")
        key = f"lsmshock-point-{i}-{tag}"
        f = client.submit(dask_point, str(sweep_dir), i, flags, log, key=key, pure=False)
        futures[f] = i
    try:
        with Stop() as stop:
            while futures:
                _started(manifest, sweep, actions, progress)
                for f in [f for f in futures if f.done()]:
                    i = futures.pop(f)
                    name = sweep.points[i].run_dir
                    if name not in progress.running:
                        progress.start(name, actions[i])
                    rc = f.result() if f.status == "finished" else 1
                    progress.end(name, settle(manifest, i, rc))
                if stop.hits:
                    break
                time.sleep(0.2)
            if stop.hits:
                _stop_dask(client, futures, cluster is not None, manifest, sweep, progress)
        return stop.hits > 0
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _started(manifest, sweep, actions, progress) -> None:
    """A start line for each point whose row turned ``running`` since the last look."""
    for row in manifest.rows():
        i = int(row["index"])
        name = sweep.points[i].run_dir
        if i in actions and row["status"] == "running" and name not in progress.running:
            progress.start(name, actions[i])


def _stop_dask(client, futures, local, manifest, sweep, progress) -> None:
    """Cancel what has not started; on our own LocalCluster, interrupt the running points
    and wait for their checkpoints."""
    client.cancel(list(futures))
    if not local:
        progress.note(
            f"stopping: {len(futures)} task(s) cancelled; points already running on the "
            "workers run to their end (the manifest shows them as they finish)"
        )
        return
    signaled: set[int] = set()
    n = interrupt_children(signaled)
    progress.note(f"stopping: SIGINT sent to {n} running point(s), which checkpoint")
    while children_alive():
        interrupt_children(signaled)
        time.sleep(0.1)
    for i in futures.values():
        name = sweep.points[i].run_dir
        if name in progress.running:
            progress.end(name, settle(manifest, i, 130))

"""Progress of a sweep on stderr: a line per point as it starts and as it ends (name,
status, wall time), each end line with the overall count and an ETA.

The ETA is the work left over the slots that run points at once: the mean wall time of
the points finished by this command, times the points still waiting, plus what the
running ones have left of that mean. Until a point has finished there is no ETA.
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from collections.abc import Callable


def duration(s: float) -> str:
    """12 s, 3 min 05 s, 2 h 07 min."""
    s = max(0.0, s)
    if s < 60:
        return f"{s:.0f} s"
    if s < 3600:
        return f"{int(s // 60)} min {int(s % 60):02d} s"
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"


class Progress:
    def __init__(
        self,
        total: int,
        to_run: int,
        slots: int,
        done_before: Counter | None = None,
        write: Callable[[str], None] | None = None,
    ):
        self.total, self.waiting, self.slots = total, to_run, max(1, slots)
        self.counts = Counter(done_before or {})
        self.running: dict[str, float] = {}
        self.walls: list[float] = []
        self.t0 = time.perf_counter()
        self.write = write or (lambda line: print(line, file=sys.stderr, flush=True))

    def _say(self, text: str) -> None:
        self.write(f"[{duration(time.perf_counter() - self.t0):>12}] {text}")

    def start(self, name: str, action: str) -> None:
        self.waiting -= 1
        self.running[name] = time.perf_counter()
        self._say(f"start {name} ({action})")

    def end(self, name: str, status: str, wall: float | None = None) -> None:
        t = self.running.pop(name, None)
        if wall is None and t is not None:
            wall = time.perf_counter() - t
        if status not in ("pending", "running"):
            self.counts[status] += 1
        if status == "completed" and wall is not None:
            self.walls.append(wall)
        took = f" in {duration(wall)}" if wall is not None else ""
        self._say(f"end   {name}: {status}{took} | {self.overall()}")

    def overall(self) -> str:
        done = sum(n for s, n in self.counts.items() if s in ("completed", "failed", "blowup"))
        parts = ", ".join(f"{n} {s}" for s, n in sorted(self.counts.items()))
        eta = self.eta()
        when = f"ETA {duration(eta)}" if eta is not None else "ETA after the first point"
        return (
            f"{done}/{self.total} done ({parts or 'none'}), {len(self.running)} running, "
            f"{max(self.waiting, 0)} waiting, {when}"
        )

    def eta(self) -> float | None:
        if not self.running and self.waiting <= 0:
            return 0.0
        if not self.walls:
            return None
        mean = sum(self.walls) / len(self.walls)
        now = time.perf_counter()
        left = sum(max(mean - (now - t), 0.0) for t in self.running.values())
        return (mean * max(self.waiting, 0) + left) / self.slots

    def note(self, text: str) -> None:
        self._say(text)

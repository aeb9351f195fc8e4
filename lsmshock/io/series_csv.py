"""``series.csv``: one row per output interval, appended and flushed as the run goes."""

from __future__ import annotations

import csv
from pathlib import Path


class SeriesWriter:
    """Append rows (dicts with fixed keys) to a CSV file, flushing each row.

    With ``resume_step`` the file is kept up to and including that step (rows written
    after the checkpoint are dropped) and appended to.
    """

    def __init__(self, path: str | Path, columns: list[str], resume_step: int | None = None):
        self.path, self.columns = Path(path), columns
        if resume_step is None:
            self._fh = self.path.open("w", newline="")
            self._writer = csv.DictWriter(self._fh, fieldnames=columns)
            self._writer.writeheader()
        else:
            with self.path.open(newline="") as fh:
                kept = [r for r in csv.DictReader(fh) if int(r["step"]) <= resume_step]
            self._fh = self.path.open("w", newline="")
            self._writer = csv.DictWriter(self._fh, fieldnames=columns)
            self._writer.writeheader()
            self._writer.writerows(kept)
        self._fh.flush()

    def append(self, row: dict) -> None:
        self._writer.writerow({k: _fmt(row[k]) for k in self.columns})
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def _fmt(v):
    return repr(v) if isinstance(v, float) else v

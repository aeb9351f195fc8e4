"""Output directories: refuse to clobber, write every file atomically.

A file is written under a temporary name in its final directory and renamed into place
when complete, so a crash or Ctrl-C never leaves a half-written file under a real name.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path


class OutputExists(Exception):
    """The output directory holds files and overwriting was not asked for."""


def prepare_dir(path: str | Path, overwrite: bool) -> Path:
    """Create ``path``; an existing non-empty directory needs ``overwrite``."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputExists(f"{p} exists and is not a directory")
    if p.is_dir() and any(p.iterdir()) and not overwrite:
        raise OutputExists(f"{p} already holds files; pass --overwrite to replace them")
    p.mkdir(parents=True, exist_ok=True)
    return p


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` on success."""
    final = Path(path)
    tmp = final.with_name(f".{final.name}.partial")
    try:
        yield tmp
        os.replace(tmp, final)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(path: str | Path, data: dict) -> None:
    write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")

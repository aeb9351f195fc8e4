"""Reading a run directory of ``lsmshock run`` back (what ``lsmshock analyze`` needs).

The names are the contract of the README's "run directory" table: ``config.toml``,
``sample.h5``, ``frames.h5``, ``series.csv``, ``run.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from lsmshock.config import Config, load_config
from lsmshock.io.frames_h5 import frame_count

REQUIRED = ("config.toml", "sample.h5", "frames.h5")
#: every file ``lsmshock run`` writes into its directory (docs/user-guide.md's table)
RUN_FILES = (
    "config.toml",
    "sample.h5",
    "sample.json",
    "sample.png",
    "network.h5",
    "frames.h5",
    "frames.xdmf",
    "series.csv",
    "run.json",
    "log.txt",
    "checkpoint.npz",
)


class NotARunDir(Exception):
    """The path is not a (readable) run directory."""


def check_run_dir(path: str | Path) -> Path:
    """The run directory as a Path; NotARunDir naming what is missing."""
    p = Path(path)
    if not p.is_dir():
        raise NotARunDir(f"{p}: not a directory")
    missing = [name for name in REQUIRED if not (p / name).is_file()]
    if missing:
        raise NotARunDir(f"{p}: not a run directory of lsmshock run (missing {', '.join(missing)})")
    try:
        n = frame_count(p / "frames.h5")
    except (OSError, ValueError) as exc:
        raise NotARunDir(f"{p}/frames.h5: unreadable ({exc})") from None
    if n < 1:
        raise NotARunDir(f"{p}/frames.h5: holds no complete frame")
    return p


def run_config(path: Path, overrides: list[str] | None = None) -> Config:
    """The run's resolved config with ``--set`` overrides; only ``analysis.*`` keys may be
    overridden (the other keys describe a run that already happened)."""
    from lsmshock.schema import ConfigError

    bad = [o for o in overrides or [] if not o.strip().startswith("analysis.")]
    if bad:
        raise ConfigError(
            [(o.split("=", 1)[0], "analyze accepts only analysis.* keys in --set") for o in bad],
            str(path / "config.toml"),
        )
    return load_config(path / "config.toml", overrides or [])


def run_info(path: Path) -> dict:
    """run.json, or {} when the run wrote none (yet)."""
    p = path / "run.json"
    return json.loads(p.read_text(encoding="utf-8")) if p.is_file() else {}


def run_series(path: Path) -> pd.DataFrame | None:
    """series.csv as a DataFrame, or None when absent or empty."""
    p = path / "series.csv"
    if not p.is_file():
        return None
    df = pd.read_csv(p)
    return df if len(df) else None

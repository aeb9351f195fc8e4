"""What the CLI's modules share: the repeated options, error output, config loading and
the thread check (lsmshock/cli.py, cli_tools.py, cli_sweep.py's callers)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

EXIT_BAD_INPUT = 2

SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Override a config key, e.g. --set voids.porosity=0.05 (TOML value; repeatable).",
    ),
]
AnalysisSetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Override an analysis.* key, e.g. --set analysis.segment_m=5e-5 (TOML value; "
        "repeatable; the run's other keys are fixed).",
    ),
]
ThreadsOption = Annotated[
    int | None,
    typer.Option(
        min=1,
        help="Numba threads [default: the CPUs this process may use, at most SLURM_CPUS_PER_TASK].",
    ),
]
ConfigsArg = Annotated[
    list[Path],
    typer.Argument(
        help="TOML config, then any overlays (e.g. configs/presets/quick.toml), merged key by "
        "key left to right; --set goes on top.",
        show_default=False,
    ),
]


def err(msg: str) -> None:
    typer.echo(msg, err=True)


def load(configs: list[Path] | None, sets: list[str] | None):
    from lsmshock.config import load_config
    from lsmshock.schema import ConfigError

    try:
        return load_config(configs or None, sets or [])
    except ConfigError as exc:
        err(str(exc))
        raise typer.Exit(EXIT_BAD_INPUT) from None


def check_threads(threads: int | None) -> None:
    """Exit 2 before any work when ``--threads`` is more than this process may use."""
    from lsmshock.threads import threads_error

    msg = threads_error(threads)
    if msg is not None:
        err(f"error: {msg}")
        raise typer.Exit(EXIT_BAD_INPUT)

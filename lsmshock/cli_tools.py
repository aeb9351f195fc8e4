"""The CLI's tool commands: ``validate`` (the elastic validation) and ``config reference``
/ ``config show``. Registered on the main app by :func:`register` (lsmshock/cli.py);
heavy imports stay inside the commands."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from lsmshock.cli_common import (
    EXIT_BAD_INPUT,
    SetOption,
    ThreadsOption,
    check_threads,
    err,
    load,
)


def validate_cmd(
    configs: Annotated[
        list[Path] | None,
        typer.Argument(
            help="Config files (a base and overlays) whose material and model to validate "
            "[default: the defaults]; the sizes, porosities and loading are the validation's.",
            show_default=False,
        ),
    ] = None,
    quick: Annotated[
        bool,
        typer.Option(
            help="0.24 mm x 0.06 mm samples, 6 um voids, porosities 0, 5, 10 % (seconds "
            "to a minute); without it the source's 1.6 mm x 0.4 mm, 50 um voids, "
            "porosities 0-10 % in steps of 2 % (about an hour)."
        ),
    ] = False,
    out: Annotated[
        Path | None, typer.Option(help="Output directory [default: runs/validate].")
    ] = None,
    set_: SetOption = None,
    overwrite: Annotated[
        bool, typer.Option(help="Replace files in an existing directory.")
    ] = False,
    threads: ThreadsOption = None,
    plot: Annotated[bool, typer.Option(help="Draw validation.png.")] = True,
) -> None:
    """Elastic validation (the source's §2.3): E and G of dense and porous samples.

    Quasi-static tension and compression (±0.1 %) give E(porosity); a transverse
    piston's shear-wave speed gives G = rho (1 - porosity) c_T^2; Walsh's relation for
    circular holes predicts G from the simulated E. Prints the table beside the source's
    values and writes validation.csv, validation.json, validation.png and config.toml.
    --set changes the material, model, seed, lattice or void keys (porosity and loading
    are the validation's). Exit codes: 0 every check holds, 1 a check fails, 2 bad input.

    Example: lsmshock validate --quick --out runs/validate-quick

    Read next: docs/reproduction.md (the measured table); docs/model.md §9.
    """
    from lsmshock.io.outdir import OutputExists, prepare_dir
    from lsmshock.sample import PorosityUnreachable
    from lsmshock.schema import ConfigError
    from lsmshock.validation import configs as sample_configs
    from lsmshock.workflows.validate import mode_of, run_validation, table_text

    check_threads(threads)
    try:
        sample_configs(mode_of(quick, configs or ()), set_ or [])
        target = prepare_dir(out if out is not None else Path("runs") / "validate", overwrite)
    except ConfigError as exc:
        err(str(exc))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except OutputExists as exc:
        err(f"error: {exc}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        err(f"[{time.perf_counter() - t0:7.1f} s] {msg}")

    try:
        result = run_validation(
            target, quick=quick, overrides=set_ or [], threads=threads, plot=plot, say=say,
            files=configs or (),
        )  # fmt: skip
    except PorosityUnreachable as exc:
        err(f"config error: voids.porosity: {exc}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    typer.echo(table_text(result))
    failed = [c for c in result.checks if not c.passed]
    typer.echo(f"{target}: {'all checks hold' if not failed else f'{len(failed)} check(s) failed'}")
    raise typer.Exit(1 if failed else 0)


def config_reference_cmd() -> None:
    """Print every config key with its type, unit, default and allowed range (Markdown).

    Example: lsmshock config reference > keys.md

    Read next: docs/config-reference.md (the same table).
    """
    from lsmshock.config import config_reference

    typer.echo(config_reference(), nl=False)


def config_show_cmd(
    configs: Annotated[
        list[Path] | None,
        typer.Argument(
            help="TOML config, then any overlays, merged left to right; omit for the defaults.",
            show_default=False,
        ),
    ] = None,
    set_: SetOption = None,
) -> None:
    """Validate a config and print it resolved (defaults filled, overlays merged,
    overrides applied), headed by what made it.

    Example: lsmshock config show configs/pzt_9p3.toml configs/presets/quick.toml

    Read next: docs/user-guide.md, "Overlays and presets".
    """
    from lsmshock.config import config_to_toml, made_from

    cfg = load(configs, set_)
    typer.echo(config_to_toml(cfg, made_from(configs, set_) or None), nl=False)


def register(app: typer.Typer, config_app: typer.Typer) -> None:
    """Add ``validate`` to the ``lsmshock`` app and ``reference``, ``show`` to its
    ``config`` group."""
    app.command("validate")(validate_cmd)
    config_app.command("reference")(config_reference_cmd)
    config_app.command("show")(config_show_cmd)

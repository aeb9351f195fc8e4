"""The ``lsmshock`` command line: thin wrappers, heavy imports inside the commands.

Exit codes: 0 success, 2 bad input (config, options, an existing output directory),
1 an unexpected failure.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from lsmshock import __version__

EXIT_BAD_INPUT = 2

app = typer.Typer(
    name="lsmshock",
    help=(
        "Lattice-spring simulation of shock compression in porous, brittle ceramics.\n\n"
        "Examples:\n\n"
        "  lsmshock build-sample configs/small.toml --out runs/small-sample\n\n"
        "  lsmshock config show configs/pzt_9p3.toml --set voids.porosity=0.12\n\n"
        "  lsmshock config reference"
    ),
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
)
config_app = typer.Typer(
    help="Inspect the config schema and resolved configs.",
    no_args_is_help=True,
    rich_markup_mode=None,
)
app.add_typer(config_app, name="config")

SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Override a config key, e.g. --set voids.porosity=0.05 (TOML value; repeatable).",
    ),
]
ConfigArg = Annotated[Path, typer.Argument(help="TOML config file.", show_default=False)]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"lsmshock {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    pass


def _err(msg: str) -> None:
    typer.echo(msg, err=True)


def _load(config: Path | None, sets: list[str] | None):
    from lsmshock.config import load_config
    from lsmshock.schema import ConfigError

    try:
        return load_config(config, sets or [])
    except ConfigError as exc:
        _err(str(exc))
        raise typer.Exit(EXIT_BAD_INPUT) from None


@app.command("build-sample")
def build_sample_cmd(
    config: ConfigArg,
    out: Annotated[
        Path | None, typer.Option(help="Output directory [default: runs/<config name>-sample].")
    ] = None,
    set_: SetOption = None,
    overwrite: Annotated[
        bool, typer.Option(help="Replace files in an existing directory.")
    ] = False,
    plot: Annotated[bool, typer.Option(help="Draw sample.png.")] = True,
) -> None:
    """Build the microstructure of a config: lattice, grains, voids, regions, bonds.

    Writes sample.h5, sample.json, sample.png and the resolved config.toml.

    Example: lsmshock build-sample configs/pzt_9p3.toml --set voids.porosity=0.05
    """
    cfg = _load(config, set_)
    from lsmshock.io.outdir import OutputExists, prepare_dir
    from lsmshock.sample import PorosityUnreachable
    from lsmshock.workflows.sample_dir import write_sample_dir

    target = out if out is not None else Path("runs") / f"{config.stem}-sample"
    try:
        target = prepare_dir(target, overwrite)
    except OutputExists as exc:
        _err(f"error: {exc}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    t0 = time.perf_counter()

    def progress(msg: str) -> None:
        _err(f"[{time.perf_counter() - t0:6.1f} s] {msg}")

    try:
        sample, notes = write_sample_dir(cfg, target, plot=plot, progress=progress)
    except PorosityUnreachable as exc:
        _err(f"config error: voids.porosity: {exc}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    for note in notes:
        _err(f"note: {note}")
    typer.echo(
        f"{target}: {sample.n_particles:,} particles, {sample.n_bonds:,} bonds, "
        f"porosity {sample.porosity:.4f}, {len(sample.void_diameter_m)} voids, "
        f"{sample.n_grains} grains, GB bond fraction {sample.gb_bond_fraction:.3f}"
    )


@config_app.command("reference")
def config_reference_cmd() -> None:
    """Print every config key with its type, unit, default and allowed range (Markdown).

    Example: lsmshock config reference > keys.md
    """
    from lsmshock.config import config_reference

    typer.echo(config_reference(), nl=False)


@config_app.command("show")
def config_show_cmd(
    config: Annotated[
        Path | None, typer.Argument(help="TOML config; omit for the defaults.", show_default=False)
    ] = None,
    set_: SetOption = None,
) -> None:
    """Validate a config and print it resolved (defaults filled, overrides applied).

    Example: lsmshock config show configs/small.toml --set grains.enabled=false
    """
    from lsmshock.config import config_to_toml

    typer.echo(config_to_toml(_load(config, set_)), nl=False)


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        _err("interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()

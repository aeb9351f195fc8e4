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
from lsmshock.cli_common import (
    EXIT_BAD_INPUT,
    AnalysisSetOption,
    ConfigsArg,
    SetOption,
    ThreadsOption,
    check_threads,
    err,
    load,
)

app = typer.Typer(
    name="lsmshock",
    help=(
        "Lattice-spring simulation of shock compression in porous, brittle ceramics.\n\n"
        "Examples:\n\n"
        "  lsmshock run configs/small.toml --out runs/small\n\n"
        "  lsmshock analyze runs/small\n\n"
        "  lsmshock build-sample configs/small.toml --out runs/small-sample\n\n"
        "  lsmshock config show configs/pzt_9p3.toml --set voids.porosity=0.12\n\n"
        "  lsmshock config reference\n\n"
        "Read next: README.md (the tour), docs/user-guide.md (every option and output), "
        "docs/model.md (the physics)."
    ),
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
)
config_app = typer.Typer(
    help="Inspect the config schema and resolved configs. Read next: "
    "docs/config-reference.md, docs/user-guide.md.",
    no_args_is_help=True,
    rich_markup_mode=None,
)
app.add_typer(config_app, name="config")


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


@app.command("build-sample")
def build_sample_cmd(
    configs: ConfigsArg,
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

    Read next: docs/user-guide.md, "The sample"; docs/model.md §2.
    """
    cfg = load(configs, set_)
    from lsmshock.config import made_from
    from lsmshock.io.outdir import OutputExists, prepare_dir
    from lsmshock.sample import PorosityUnreachable
    from lsmshock.workflows.sample_dir import write_sample_dir

    target = out if out is not None else Path("runs") / f"{configs[0].stem}-sample"
    try:
        target = prepare_dir(target, overwrite)
    except OutputExists as exc:
        err(f"error: {exc}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    t0 = time.perf_counter()

    def progress(msg: str) -> None:
        err(f"[{time.perf_counter() - t0:6.1f} s] {msg}")

    try:
        sample, notes = write_sample_dir(
            cfg, target, plot=plot, progress=progress, sources=made_from(configs, set_)
        )
    except PorosityUnreachable as exc:
        err(f"config error: voids.porosity: {exc}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    for note in notes:
        err(f"note: {note}")
    typer.echo(
        f"{target}: {sample.n_particles:,} particles, {sample.n_bonds:,} bonds, "
        f"porosity {sample.porosity:.4f}, {len(sample.void_diameter_m)} voids, "
        f"{sample.n_grains} grains, GB bond fraction {sample.gb_bond_fraction:.3f}"
    )


@app.command("run")
def run_cmd(
    configs: ConfigsArg,
    out: Annotated[
        Path | None, typer.Option(help="Run directory [default: runs/<config name>].")
    ] = None,
    set_: SetOption = None,
    sample: Annotated[
        Path | None,
        typer.Option(help="Use this sample.h5 instead of building one from the config."),
    ] = None,
    overwrite: Annotated[bool, typer.Option(help="Replace an existing run directory.")] = False,
    resume: Annotated[
        bool, typer.Option(help="Continue an interrupted run from its last checkpoint.")
    ] = False,
    threads: ThreadsOption = None,
) -> None:
    """Run the lattice-spring shock simulation of a config into its own directory.

    Writes config.toml, sample.h5/json/png, frames.h5 (+ frames.xdmf for ParaView),
    series.csv, run.json, log.txt and checkpoint.npz. Exit codes: 0 completed, 2 bad
    input, 3 blow-up, 130 interrupted (continue with --resume).

    Examples: lsmshock run configs/small.toml --set run.duration_s=20e-9

    lsmshock run configs/pzt_9p3.toml configs/presets/quick.toml (the quick look)

    Read next: docs/user-guide.md, "The run directory"; docs/tradeoff.md (presets).
    """
    cfg = load(configs, set_)
    check_threads(threads)
    if overwrite and resume:
        err("error: --overwrite and --resume exclude each other")
        raise typer.Exit(EXIT_BAD_INPUT)
    from lsmshock.config import made_from
    from lsmshock.io.outdir import OutputExists, prepare_dir
    from lsmshock.sample import PorosityUnreachable
    from lsmshock.schema import ConfigError
    from lsmshock.solver import TimeStepTooLarge
    from lsmshock.workflows.run import ResumeMismatch, run_directory
    from lsmshock.workflows.sample_dir import check_sample, copy_sample, write_sample_dir

    target = out if out is not None else Path("runs") / configs[0].stem
    sources = made_from(configs, set_)
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        err(f"[{time.perf_counter() - t0:7.1f} s] {msg}")

    try:
        if not resume:
            if sample is not None:  # refused before any directory is made
                check_sample(sample, cfg)
            target = prepare_dir(target, overwrite)
            if sample is None:
                write_sample_dir(cfg, target, progress=say, sources=sources)
            else:
                copy_sample(sample, target)
        elif not target.is_dir():
            raise ResumeMismatch(f"{target} does not exist")
        bar = _ProgressBar()
        result = run_directory(
            cfg, target, resume=resume, threads=threads, say=say, progress=bar.update,
            sources=sources,
        )  # fmt: skip
        bar.close()
    except (OutputExists, ResumeMismatch, TimeStepTooLarge) as exc:
        err(f"error: {exc}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except ConfigError as exc:
        err(str(exc))
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except PorosityUnreachable as exc:
        err(f"config error: voids.porosity: {exc}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    if result.status != "completed":
        err(result.message)
    typer.echo(
        f"{target}: {result.status}, {result.summary['step']:,} steps, "
        f"{result.summary['bond_updates_per_s']:.3g} bond-updates/s"
    )
    raise typer.Exit(result.exit_code)


class _ProgressBar:
    """One progress line on stderr: steps, simulated ns, ETA, broken bonds.

    On a terminal the line is redrawn in place; otherwise a line is printed at most
    every 10 s, so logs of batch jobs stay short.
    """

    def __init__(self):
        self.tty = sys.stderr.isatty()
        self.last = 0.0
        self.broken = 0

    def update(self, p: dict) -> None:
        if p["broken_bonds"] is not None:
            self.broken = p["broken_bonds"]
        now = time.perf_counter()
        if not self.tty and now - self.last < 10 and p["step"] < p["total"]:
            return
        self.last = now
        rate = p["stepped"] / p["wall_s"] if p["wall_s"] > 0 else 0.0
        eta = (p["total"] - p["step"]) / rate if rate > 0 else float("nan")
        frac = p["step"] / p["total"]
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        line = (
            f"[{bar}] {p['step']:,}/{p['total']:,} steps  {p['time_s'] * 1e9:8.2f} ns  "
            f"ETA {eta:6.0f} s  broken bonds (all regions) {self.broken:,}"
        )
        sys.stderr.write(("\r" + line) if self.tty else line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.tty:
            sys.stderr.write("\n")


@app.command("analyze")
def analyze_cmd(
    run_dirs: Annotated[
        list[Path], typer.Argument(help="Run directories of lsmshock run.", show_default=False)
    ],
    set_: AnalysisSetOption = None,
    out: Annotated[
        Path | None,
        typer.Option(help="Where the comparison of several runs goes [default: runs/comparison]."),
    ] = None,
    figures: Annotated[bool, typer.Option(help="Draw the figures.")] = True,
    movie: Annotated[
        bool | None,
        typer.Option(
            "--movie/--no-movie",
            help="Write figures/shock.mp4 (figures/shock.gif without ffmpeg): the damage map "
            "over the y-averaged stress and velocity, one movie frame per stored frame "
            "[default: on with the figures for runs of 10 frames or more].",
            show_default=False,
        ),
    ] = None,
    reuse: Annotated[
        bool,
        typer.Option(help="Skip a run whose analysis/summary.json is newer than its frames.h5."),
    ] = False,
) -> None:
    """Analyse run directories: wave profiles, fronts, damage, void collapse, shielding.

    Writes analysis/ (CSV, JSON, OVITO export) and figures/ inside each run directory;
    given several, also a comparison table and figure in --out. Only analysis.* keys may
    be set (the [analysis] section of the reference).

    Example: lsmshock analyze runs/pzt_9p3 --set analysis.segment_m=5e-5

    Read next: docs/user-guide.md, "Analysing runs" (every column); docs/model.md §8.
    """
    from lsmshock.io.run_dir import NotARunDir
    from lsmshock.schema import ConfigError
    from lsmshock.workflows.analyze import analyze_run, compare_runs, summary_if_fresh

    t0 = time.perf_counter()

    def say(msg: str) -> None:
        err(f"[{time.perf_counter() - t0:7.1f} s] {msg}")

    summaries = []
    try:
        for path in run_dirs:
            summary = summary_if_fresh(path, set_ or []) if reuse else None
            if summary is None:
                summary = analyze_run(path, set_ or [], figures=figures, movie=movie, say=say)
            else:
                say(f"{path}: analysis is up to date (--reuse)")
            summaries.append((path, summary))
            typer.echo(_summary_line(path, summary))
        if len(run_dirs) > 1:
            target = out if out is not None else Path("runs") / "comparison"
            table = compare_runs(summaries, target, figures=figures)
            typer.echo(f"{target}: comparison of {len(table)} runs")
    except (NotARunDir, FileNotFoundError) as exc:
        err(f"error: {exc}")
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except ConfigError as exc:
        err(str(exc))
        raise typer.Exit(EXIT_BAD_INPUT) from None


def _summary_line(path: Path, s: dict) -> str:
    def mm(v):
        return "none" if v is None else f"{v * 1e3:.3f} mm"

    ratio = s.get("shield_ratio")
    return (
        f"{path}: shielded length {mm(s.get('shielded_length_m'))} "
        f"(ratio {'none' if ratio is None else f'{ratio:.3f}'}, from the "
        f"{s.get('shield_method')}), mean damage {s.get('mean_damage', float('nan')):.3f}, "
        f"{s.get('n_collapsed')}/{s.get('n_voids')} voids collapsed"
    )


from lsmshock.cli_sweep import register as _register_sweep  # noqa: E402
from lsmshock.cli_tools import register as _register_tools  # noqa: E402

_register_sweep(app)  # sweep, sweep-point, sweep-analyze (lsmshock/cli_sweep.py)
_register_tools(app, config_app)  # validate, config reference / show (lsmshock/cli_tools.py)


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        err("interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()

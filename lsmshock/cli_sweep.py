"""The sweep commands of the CLI: ``sweep``, ``sweep-point`` and ``sweep-analyze``.

Registered on the main app by :func:`register` (lsmshock/cli.py); heavy imports stay
inside the commands. Exit codes of ``sweep``: 0 every point completed, 1 a point failed
(or runs elsewhere still), 2 bad input (before any run starts), 3 a point blew up (none
failed), 130 interrupted (run the same command again to resume). docs/sweeps.md.
"""

from __future__ import annotations

import importlib.util
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

EXIT_BAD_INPUT = 2


class Executor(StrEnum):
    local = "local"
    dask = "dask"
    slurm = "slurm"


def _err(msg: str) -> None:
    typer.echo(msg, err=True)


def _bad(msg: str) -> typer.Exit:
    _err(msg)
    return typer.Exit(EXIT_BAD_INPUT)


Axes = Annotated[
    list[str] | None,
    typer.Option(
        "--grid",
        metavar="KEY=V1,V2,...",
        help="A swept key and its values "
        "(each parsed as --set parses a value); the points are the Cartesian "
        "product of the --grid axes (repeatable).",
    ),
]
Zips = Annotated[
    list[str] | None,
    typer.Option(
        "--zip",
        metavar="KEY=V1,V2,...",
        help="A key whose values advance "
        "together with the other --zip keys' (as many values each; repeatable).",
    ),
]
Sets = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Fix a config key for every point (TOML value; repeatable).",
    ),
]
Figures = Annotated[bool, typer.Option(help="Draw each run's figures and the comparison's.")]
SeedKey = Annotated[str, typer.Option(help="The axis the aggregate takes its statistics over.")]


def sweep_cmd(
    sources: Annotated[
        list[Path],
        typer.Argument(
            help="A TOML config (then any overlays), or a sweep file "
            "(a [sweep] table: config, grid, zip, set, out).",
            show_default=False,
        ),
    ],
    grid: Axes = None,
    zip_: Zips = None,
    set_: Sets = None,
    out: Annotated[
        Path | None, typer.Option(help="Sweep directory [default: runs/<config name>-sweep].")
    ] = None,
    executor: Annotated[Executor, typer.Option(help="Where the points run.")] = Executor.local,
    jobs: Annotated[
        int | None,
        typer.Option(
            min=1,
            help="Points at a time (local; dask's own LocalCluster) [default: CPUs // threads].",
        ),
    ] = None,
    threads: Annotated[
        int | None, typer.Option(min=1, help="Numba threads of each point [default: 1].")
    ] = None,
    force: Annotated[
        bool, typer.Option(help="Allow jobs x threads above this machine's CPUs.")
    ] = False,
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="dask: a scheduler's address, e.g. tcp://10.0.0.5:8786 "
            "[default: a LocalCluster started here]."
        ),
    ] = None,
    partition: Annotated[str | None, typer.Option(help="slurm: --partition.")] = None,
    time_limit: Annotated[
        str | None, typer.Option("--time", help="slurm: --time of each task, e.g. 02:00:00.")
    ] = None,
    max_running: Annotated[
        int | None, typer.Option(min=1, help="slurm: array tasks at a time (%K).")
    ] = None,
    sbatch_arg: Annotated[
        list[str] | None,
        typer.Option(help="slurm: another #SBATCH line, e.g. --sbatch-arg=--mem=8G."),
    ] = None,
    submit: Annotated[
        bool, typer.Option(help="slurm: submit with sbatch when it is on PATH.")
    ] = True,
    retry_failed: Annotated[
        bool, typer.Option(help="Run failed and blown-up points again, from nothing.")
    ] = False,
    analyze: Annotated[
        bool, typer.Option(help="Analyse each completed point; write DIR/comparison/.")
    ] = False,
    figures: Figures = True,
    seed_key: SeedKey = "seed",
    dry_run: Annotated[bool, typer.Option(help="List the points and exit.")] = False,
) -> None:
    """Run a config over a grid of values: a run directory per point, in parallel.

    Writes DIR/<key=value,...>/ (a run directory of lsmshock run) per point,
    DIR/manifest.csv (a row per point: status, wall time, exit code), DIR/sweep.json and
    DIR/base.toml; with --analyze, DIR/comparison/ (comparison.csv, aggregate.csv over
    the seed axis, figures). The same command again skips completed points, resumes
    interrupted ones and (--retry-failed) retries failed ones; another sweep in DIR is
    refused. Exit codes: 0 all completed, 1 a point failed, 2 bad input, 3 a blow-up,
    130 interrupted.

    Example: lsmshock sweep configs/small.toml --grid voids.porosity=0.05,0.093
    --grid seed=1,2 --out runs/small-sweep --jobs 2 --threads 1 --analyze

    Read next: docs/sweeps.md (executors, manifest, resume, the aggregate).
    """
    from lsmshock.schema import ConfigError
    from lsmshock.sweep import parse, spec

    if scheduler is not None and executor is not Executor.dask:
        raise _bad("error: --scheduler is an option of --executor dask")
    if executor is Executor.dask and importlib.util.find_spec("distributed") is None:
        raise _bad('error: --executor dask needs dask.distributed: pip install -e ".[sweep]"')
    try:
        sweep_file = parse.read_sweep_file(sources[0])
        files, sets, axes, zips = list(sources), list(set_ or []), [], []
        if sweep_file is not None:
            files = [*sweep_file["config"], *sources[1:]]
            sets = [*sweep_file["set"], *sets]
            axes, zips = list(sweep_file["grid"]), list(sweep_file["zip"])
            out = out if out is not None else sweep_file["out"]
        axes += [parse.parse_axis(g, "--grid") for g in grid or []]
        zips += [parse.parse_axis(z, "--zip") for z in zip_ or []]
        threads, jobs = _budget(executor, jobs, threads, force, scheduler is not None)
        sweep = spec.build_sweep(files, sets, axes, zips)
    except ConfigError as exc:
        raise _bad(str(exc)) from None
    except ValueError as exc:
        raise _bad(f"error: {exc}") from None
    target = out if out is not None else Path("runs") / f"{files[0].stem}-sweep"
    if dry_run:
        for p in sweep.points:
            typer.echo(f"{p.index:4d}  {target / p.run_dir}")
        raise typer.Exit(0)
    from lsmshock.sweep.drive import drive

    options = {"partition": partition, "time": time_limit, "max_running": max_running}
    rc = drive(
        target,
        sweep,
        executor=executor.value,
        jobs=jobs,
        threads=threads,
        scheduler=scheduler,
        slurm=options,
        sbatch_args=sbatch_arg or [],
        submit=submit,
        retry_failed=retry_failed,
        analyze=analyze,
        figures=figures,
        seed_key=seed_key,
        say=_err,
        echo=typer.echo,
    )
    raise typer.Exit(rc)


def _budget(executor: Executor, jobs: int | None, threads: int | None, force: bool, remote: bool):
    """(threads of each point, points at a time): T defaults to 1 (or CPUs // J), J to
    CPUs // T; J x T above the CPUs is refused unless forced (local, or dask's own
    LocalCluster; a remote cluster's workers decide, Slurm's allocation too)."""
    from lsmshock.threads import available_cpus, threads_error

    cpus = available_cpus()
    if executor is Executor.slurm:
        return threads or 1, 1
    if remote:  # the workers' machines, not this one, bound the threads of each point
        return threads or 1, jobs or 1
    if (msg := threads_error(threads)) is not None:
        raise ValueError(msg)
    threads = threads or (max(1, cpus // jobs) if jobs else 1)
    jobs = jobs or max(1, cpus // threads)
    if jobs * threads > cpus and not force:
        msg = f"--jobs {jobs} x --threads {threads} = {jobs * threads} threads on {cpus} CPU(s)"
        raise ValueError(f"{msg} here; pass --force to run them anyway")
    return threads, jobs


def sweep_point_cmd(
    sweep_dir: Annotated[Path, typer.Argument(help="The sweep directory.", show_default=False)],
    index: Annotated[int, typer.Option(help="The point (manifest.csv's index).")],
    threads: Annotated[
        int | None, typer.Option(min=1, help="Numba threads [default: the CPUs].")
    ] = None,
    retry_failed: Annotated[bool, typer.Option(help="Run a failed point again.")] = False,
    analyze: Annotated[bool, typer.Option(help="Analyse the completed run.")] = False,
    figures: Figures = True,
) -> None:
    """Run one point of a sweep in this process (what every executor runs; a Slurm
    array task's body): skip it when completed, resume it when interrupted.

    Example: lsmshock sweep-point runs/small-sweep --index 3 --threads 2

    Read next: docs/sweeps.md, "Executors" (the Slurm array runs this).
    """
    import signal

    if not (sweep_dir / "sweep.json").is_file():
        raise _bad(f"error: {sweep_dir}: not a sweep directory (no sweep.json)")
    from lsmshock.sweep.point import run_point
    from lsmshock.threads import default_threads, threads_error

    if (msg := threads_error(threads)) is not None:
        raise _bad(f"error: {msg}")

    def stop(signum, frame):  # SIGTERM outside the run's own handler: stop as Ctrl-C does
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    rc = run_point(
        sweep_dir,
        index,
        threads=threads or default_threads(),
        retry_failed=retry_failed,
        analyze=analyze,
        figures=figures,
    )
    raise typer.Exit(rc)


def sweep_analyze_cmd(
    sweep_dir: Annotated[Path, typer.Argument(help="The sweep directory.", show_default=False)],
    figures: Figures = True,
    seed_key: SeedKey = "seed",
) -> None:
    """Analyse a sweep's completed points (reusing up-to-date analyses) and write
    DIR/comparison/: comparison.csv, aggregate.csv over the seed axis, figures.

    Example: lsmshock sweep-analyze runs/small-sweep

    Read next: docs/sweeps.md (comparison.csv, aggregate.csv, the figures).
    """
    if not (sweep_dir / "sweep.json").is_file():
        raise _bad(f"error: {sweep_dir}: not a sweep directory (no sweep.json)")
    from lsmshock.sweep.drive import compare

    raise typer.Exit(
        compare(sweep_dir, figures=figures, seed_key=seed_key, say=_err, echo=typer.echo)
    )


def register(app: typer.Typer) -> None:
    """Add the sweep commands to the ``lsmshock`` app."""
    app.command("sweep")(sweep_cmd)
    app.command("sweep-point")(sweep_point_cmd)
    app.command("sweep-analyze")(sweep_analyze_cmd)

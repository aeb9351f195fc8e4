"""``lsmshock run``: a shock run into its own directory, losing nothing on a stop.

Loop (a chunk is at most ``run.chunk_steps`` steps and ends at every output step):

1. advance the compiled chunk;
2. check health: a non-finite state or an energy runaway ends the run as ``blowup``;
3. write what is due: a series.csv row, a frames.h5 snapshot (+ frames.xdmf) followed by
   checkpoint.npz;
4. report progress; on SIGINT / SIGTERM write a checkpoint and stop as ``interrupted``.

Chunk boundaries depend only on the step count, so ``--resume`` from a checkpoint
continues exactly as the uninterrupted run would have (same thread count).
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numba

from lsmshock.config import Config, config_to_toml, load_config
from lsmshock.frames import frame_fields
from lsmshock.io.checkpoint import load_checkpoint, save_checkpoint
from lsmshock.io.frames_h5 import FrameWriter
from lsmshock.io.network_h5 import write_network
from lsmshock.io.outdir import write_json, write_text
from lsmshock.io.provenance import versions
from lsmshock.io.sample_h5 import read_sample
from lsmshock.io.series_csv import SeriesWriter
from lsmshock.io.xdmf import write_xdmf
from lsmshock.kernels import cache_is_warm
from lsmshock.observables import SERIES_COLUMNS, contact_candidates
from lsmshock.solver import Simulation
from lsmshock.threads import use_threads

EXIT = {"completed": 0, "failed": 1, "blowup": 3, "interrupted": 130}


class ResumeMismatch(Exception):
    """--resume was asked for a directory that cannot be resumed with this config."""


@dataclass
class RunResult:
    status: str
    message: str
    summary: dict

    @property
    def exit_code(self) -> int:
        return EXIT[self.status]


@dataclass(frozen=True)
class Schedule:
    """Steps of the run and of its outputs, from the config and dt."""

    total: int
    series_every: int
    frame_every: int
    chunk: int

    @classmethod
    def of(cls, cfg: Config, dt: float) -> Schedule:
        return cls(
            total=max(1, math.ceil(cfg.run.duration_s / dt - 1e-9)),
            series_every=max(1, round(cfg.output.series_interval_s / dt)),
            frame_every=max(1, round(cfg.output.frame_interval_s / dt)),
            chunk=cfg.run.chunk_steps,
        )

    def next_stop(self, step: int) -> int:
        """The next chunk boundary after ``step``."""
        nxt = [
            self.total,
            _next_multiple(step, self.chunk),
            _next_multiple(step, self.series_every),
            _next_multiple(step, self.frame_every),
        ]
        return min(nxt)


def _next_multiple(step: int, every: int) -> int:
    return (step // every + 1) * every


class _Stop:
    """SIGINT / SIGTERM set a flag that the loop reads between chunks."""

    def __init__(self):
        self.signum: int | None = None

    def __enter__(self):
        self._old = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def _handle(self, signum, _frame):
        self.signum = signum

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


def run_directory(
    cfg: Config,
    out: Path,
    *,
    resume: bool,
    threads: int | None,
    say: Callable[[str], None] = lambda m: None,
    progress: Callable[[dict], None] = lambda p: None,
    sources: list[str] | None = None,
) -> RunResult:
    """Run ``cfg`` in ``out``, which the caller prepared with sample.h5 in it;
    ``sources`` (config.made_from) head the config.toml it writes."""
    n_threads = use_threads(threads)
    log = (out / "log.txt").open("a" if resume else "w")

    def tell(msg: str) -> None:
        log.write(msg + "\n")
        log.flush()
        say(msg)

    if resume:
        _check_resumable(cfg, out)
    else:
        write_text(out / "config.toml", config_to_toml(cfg, sources))
    sample = read_sample(out / "sample.h5")
    if not cache_is_warm():
        tell(
            "compiling the kernels: about a minute, once per lsmshock version (cached in "
            f"{numba.config.CACHE_DIR})"
        )
    sim = Simulation(sample, cfg)
    if not resume or not (out / "network.h5").is_file():
        write_network(out / "network.h5", sim.net)  # what analyze reads of the run
    sched = Schedule.of(cfg, sim.dt_s)
    base = {
        "status": "running",
        "versions": versions(),
        "threads": n_threads,
        "particles": sample.n_particles,
        "bonds": sim.net.n_bonds,
        "dropped_bonds": sim.net.n_dropped_bonds,
        "dt_s": sim.dt_s,
        "dt_bound_s": sim.dt_bound_s,
        "steps_total": sched.total,
    }
    fields = frame_fields(cfg)
    specs = {name: f.spec for name, f in fields.items()}
    attrs = {"dt_s": sim.dt_s, "spacing_m": sample.spacing_m, "width_m": sample.width_m}
    if resume:
        state, meta = load_checkpoint(out / "checkpoint.npz")
        sim.restore(state)
        frames = FrameWriter(out / "frames.h5", sample.n_particles, specs, attrs, resume=True)
        frames.truncate(int(meta["n_frames"]))
        series = SeriesWriter(out / "series.csv", SERIES_COLUMNS, resume_step=sim.step)
        wall_before = float(meta["wall_s"])
        tell(f"resumed at step {sim.step} ({sim.time_s * 1e9:.2f} ns)")
    else:
        frames = FrameWriter(out / "frames.h5", sample.n_particles, specs, attrs)
        series = SeriesWriter(out / "series.csv", SERIES_COLUMNS)
        wall_before = 0.0
        series.append(sim.diagnostics())
        _write_frame(sim, frames, out, fields)
        _checkpoint(sim, frames, out, wall_before)
    tell(
        f"{sample.n_particles:,} particles, {sim.net.n_bonds:,} bonds, dt = "
        f"{sim.dt_s:.4g} s ({sim.dt_s / sim.dt_bound_s:.3g} x bound {sim.dt_bound_s:.4g} s),"
        f" {sched.total:,} steps, {n_threads} thread(s)"
    )
    write_json(out / "run.json", {**base, "step": sim.step})

    t0 = time.perf_counter()
    stepped, stepping_s = 0, 0.0
    status, message = "completed", ""
    try:
        with _Stop() as stop:
            while sim.step < sched.total:
                n = sched.next_stop(sim.step) - sim.step
                ts = time.perf_counter()
                sim.advance(n, keep_pairs=True)  # the list from the last chunk (or checkpoint)
                stepping_s += time.perf_counter() - ts
                stepped += n
                due = sim.step % sched.series_every == 0 or sim.step == sched.total
                row = sim.diagnostics() if due else None
                ok, why = sim.healthy(row)  # reuses the row's energies
                if not ok:
                    status = "blowup"
                    message = (
                        f"blow-up at step {sim.step} (t = {sim.time_s:.4g} s): {why}; "
                        f"try a smaller time step (run.dt_safety = "
                        f"{cfg.run.dt_safety:g} now, or run.dt_s)"
                    )
                    break
                if row is not None:
                    series.append(row)
                wall = wall_before + time.perf_counter() - t0
                if sim.step % sched.frame_every == 0 or sim.step == sched.total:
                    _write_frame(sim, frames, out, fields)
                    _checkpoint(sim, frames, out, wall)
                    broken = row["broken_bonds"] if row else sim.broken_counts()[0]
                    log.write(
                        f"frame {frames.n_frames - 1}: step {sim.step}, t = "
                        f"{sim.time_s * 1e9:.2f} ns, broken bonds (all regions) {broken}, contact "
                        f"candidates {contact_candidates(sim.state)}, wall {wall:.1f} s\n"
                    )
                    log.flush()
                progress(
                    {
                        "step": sim.step,
                        "total": sched.total,
                        "time_s": sim.time_s,
                        "wall_s": time.perf_counter() - t0,
                        "stepped": stepped,
                        "broken_bonds": row["broken_bonds"] if row else None,
                    }
                )
                if stop.signum is not None:
                    _checkpoint(sim, frames, out, wall)
                    status = "interrupted"
                    message = (
                        f"interrupted by signal {stop.signum} at step {sim.step}; "
                        f"continue with --resume"
                    )
                    break
    except Exception as exc:  # recorded in run.json, then re-raised for the CLI to report
        status, message = "failed", f"{type(exc).__name__}: {exc}"
        raise
    finally:
        wall = time.perf_counter() - t0
        summary = _finish(
            out, base, sim, status, message, stepped, stepping_s, wall, wall_before, frames, tell
        )
        series.close()
        log.close()
    return RunResult(status, message, summary)


def _write_frame(sim: Simulation, frames: FrameWriter, out: Path, fields) -> None:
    frames.append(sim.step, sim.time_s, {name: f.take(sim) for name, f in fields.items()})
    write_xdmf(out / "frames.h5", out / "frames.xdmf")


def _checkpoint(sim: Simulation, frames: FrameWriter, out: Path, wall: float) -> None:
    meta = {"n_frames": frames.n_frames, "wall_s": wall}
    spring = sim.stepper.law.kt > 0  # the capped law's stretches are all zero
    save_checkpoint(out / "checkpoint.npz", sim.state, meta, with_stick=spring)


def _finish(out, base, sim, status, message, stepped, stepping_s, wall, wall_before, frames, tell):
    """Close the frames, write run.json (bond-updates/s over the stepping time only)."""
    frames.close()
    rate = sim.net.n_bonds * stepped / stepping_s if stepping_s > 0 else 0.0
    summary = {
        **base,
        "status": status,
        "message": message,
        "step": sim.step,
        "time_s": sim.time_s,
        "steps_this_session": stepped,
        "wall_s": wall,
        "stepping_s": stepping_s,
        "wall_s_total": wall_before + wall,
        "bond_updates_per_s": rate,
        "n_frames": frames.n_frames,
        "state_sha256": sim.state_sha256(),
    }
    write_json(out / "run.json", summary)
    tell(
        f"{status}: step {sim.step}, t = {sim.time_s * 1e9:.2f} ns, wall {wall:.1f} s, "
        f"{rate:.3g} bond-updates/s" + (f"; {message}" if message else "")
    )
    return summary


def _check_resumable(cfg: Config, out: Path) -> None:
    if not (out / "checkpoint.npz").is_file():
        raise ResumeMismatch(f"{out} has no checkpoint.npz to resume from")
    stored = load_config(out / "config.toml")
    if stored != cfg:
        raise ResumeMismatch(
            f"the config differs from {out / 'config.toml'}; a run resumes "
            f"only with the config it started with"
        )


def simulation_at_checkpoint(run_dir: Path, overrides: list[str] | None = None) -> Simulation:
    """A Simulation of a run directory's sample.h5 and config.toml (with ``overrides``,
    ``--set`` style), restored to its checkpoint.npz: the state a study or a benchmark
    times (scripts/profile_state.py)."""
    run_dir = Path(run_dir)
    cfg = load_config(run_dir / "config.toml", overrides)
    sim = Simulation(read_sample(run_dir / "sample.h5"), cfg)
    sim.restore(load_checkpoint(run_dir / "checkpoint.npz")[0])
    return sim

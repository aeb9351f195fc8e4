"""Shared helpers: small configs built from the defaults plus overrides, and the
one-thread fixture of the modules whose scenes are small."""

from __future__ import annotations

import pytest

from lsmshock.config import load_config
from lsmshock.sample import build_sample
from lsmshock.scenes import SMALL


def small_config(*extra: str):
    return load_config(None, [*SMALL, *extra])


def small_sample(*extra: str):
    return build_sample(small_config(*extra))[0]


@pytest.fixture(scope="module")
def one_numba_thread():
    """Numba on one thread for a module, the count before restored after: scenes of a few
    hundred particles step 10-20x faster on one thread than on two (each kernel's parallel
    region costs more than its work, worse on a busy machine). Results do not depend on
    the thread count (tests/cli/test_run.py). A module uses it with
    ``pytestmark = pytest.mark.usefixtures("one_numba_thread")``."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


@pytest.fixture(scope="session")
def porous_sample():
    return small_sample()


def through_checkpoint(sim, path):
    """``sim``'s state written to checkpoint.npz at ``path`` and read back, as a resumed
    run gets it (the spring friction's stretches carried when that law is on)."""
    from lsmshock.io.checkpoint import load_checkpoint, save_checkpoint

    save_checkpoint(path, sim.state, {}, with_stick=sim.stepper.law.kt > 0)
    return load_checkpoint(path)[0]


def run_rows(cfg, out):
    """``cfg`` run through ``run_directory`` into the new directory ``out`` (no plots,
    1 thread): (RunResult, series.csv rows as floats)."""
    import csv

    from lsmshock.io.outdir import prepare_dir
    from lsmshock.workflows.run import run_directory
    from lsmshock.workflows.sample_dir import write_sample_dir

    prepare_dir(out, overwrite=False)
    write_sample_dir(cfg, out, plot=False)
    result = run_directory(cfg, out, resume=False, threads=1)
    with (out / "series.csv").open() as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    return result, rows

"""Shared helpers: small configs built from the defaults plus overrides."""

from __future__ import annotations

import pytest

from lsmshock.config import load_config
from lsmshock.sample import build_sample
from lsmshock.scenes import SMALL


def small_config(*extra: str):
    return load_config(None, [*SMALL, *extra])


def small_sample(*extra: str):
    return build_sample(small_config(*extra))[0]


@pytest.fixture(scope="session")
def porous_sample():
    return small_sample()


def through_checkpoint(sim, path):
    """``sim``'s state written to checkpoint.npz at ``path`` and read back, as a resumed
    run gets it (the spring friction's stretches carried when that law is on)."""
    from lsmshock.io.checkpoint import load_checkpoint, save_checkpoint

    save_checkpoint(path, sim.state, {}, with_stick=sim.stepper.law.kt > 0)
    return load_checkpoint(path)[0]

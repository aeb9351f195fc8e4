"""checkpoint.npz: the State written and read back, the versions this code reads, and the
one it refuses."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import small_config

from lsmshock.io.checkpoint import (
    NOT_KEPT_BEFORE,
    V1_ACC,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
    state_arrays,
    state_from_arrays,
)
from lsmshock.kernels.records import ACC_DTYPE
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation


@pytest.fixture(scope="module")
def stepped():
    """A tiny porous scene (~700 particles: the JIT-off lane steps it in pure Python)
    under a flyer, stepped until bonds broke."""
    cfg = small_config(
        "lattice.length_m=36e-6",
        "lattice.width_m=16e-6",
        "voids.diameter_m=3e-6",
        "voids.tolerance=0.01",
        "grains.size_m=5e-6",
        "loading.kind=flyer",
        "loading.flyer_thickness_m=8e-6",
        "loading.velocity_m_s=600",
    )
    sim = Simulation(build_sample(cfg)[0], cfg)
    sim.advance(200)
    assert sim.broken_counts()[0] > 0
    return sim


def _same(a, b, but=()):
    assert a.step == b.step
    for name in ("u", "v", "f", "intact", "slot_power", "slot_energy", "stick"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert a.acc.dtype == b.acc.dtype
    for name in ACC_DTYPE.names:
        if name not in but:
            assert np.array_equal(a.acc[name], b.acc[name]), name
    for name in ("cand", "offsets", "partners", "fast", "ref", "half_skin2"):
        assert np.array_equal(getattr(a.pairs, name), getattr(b.pairs, name)), name
    assert tuple(a.pairs.grid[:4]) == tuple(b.pairs.grid[:4])


def test_a_checkpoint_holds_the_state_bit_for_bit(stepped, tmp_path):
    save_checkpoint(tmp_path / "c.npz", stepped.state, {"n_frames": 3}, with_stick=True)
    back, meta = load_checkpoint(tmp_path / "c.npz")
    _same(stepped.state, back)
    assert meta == {"n_frames": 3}


def _as_version_1(state, with_pairs: bool) -> dict:
    """The arrays an lsmshock of format 1 wrote for ``state`` (acc as 10 indexed floats)."""
    a = {k: v for k, v in state_arrays(state, with_stick=False).items() if k != "format_version"}
    a["acc"] = np.array([float(state.acc[name][0]) for name in V1_ACC])
    if not with_pairs:
        a = {k: v for k, v in a.items() if not k.startswith("pairs_")}
    return a


def test_version_1_is_read_and_resumes_onto_the_same_trajectory(stepped):
    old = state_from_arrays(_as_version_1(stepped.state, with_pairs=True))
    assert old.acc.dtype == ACC_DTYPE
    _same(stepped.state, old, but=(*NOT_KEPT_BEFORE, "last_dissipated_j"))
    assert all(np.isnan(old.acc[name][0]) for name in NOT_KEPT_BEFORE)
    assert old.acc["last_dissipated_j"][0] == 0  # not in version 1; the next step sets it
    cfg = stepped.cfg
    ahead, resumed = Simulation(stepped.sample, cfg), Simulation(stepped.sample, cfg)
    ahead.restore(stepped.state.copy())
    resumed.restore(old)
    ahead.advance(40, keep_pairs=True)
    resumed.advance(40, keep_pairs=True)
    assert resumed.state_sha256() == ahead.state_sha256()


def test_version_1_without_a_pair_list_gets_one_built(stepped):
    old = state_from_arrays(_as_version_1(stepped.state, with_pairs=False))
    assert old.pairs is None
    sim = Simulation(stepped.sample, stepped.cfg)
    sim.restore(old)
    assert old.pairs is not None and len(old.pairs.cand) > 0


def test_a_newer_version_is_refused(stepped):
    arrays = state_arrays(stepped.state, with_stick=False) | {"format_version": np.array(99)}
    with pytest.raises(CheckpointError, match="format 99 is newer"):
        state_from_arrays(arrays)


def test_format_3_before_the_momentum_balance_reads_it_as_unknown(stepped):
    """A format-3 checkpoint written before the momentum balance's accumulators: every
    other accumulator comes back as written, the dashpot's impulse and the released
    momentum as NaN (series.csv's balance then says unknown instead of being wrong), the
    dashpot's last force 0."""
    a = state_arrays(stepped.state, with_stick=False)
    new = {*NOT_KEPT_BEFORE, "dashpot_fx_n", "dashpot_fy_n"}
    kept = [(n, ACC_DTYPE[n]) for n in ACC_DTYPE.names if n not in new]
    old_acc = np.zeros(1, np.dtype(kept))
    for name in old_acc.dtype.names:
        old_acc[name] = stepped.state.acc[name]
    back = state_from_arrays(a | {"acc": old_acc})
    assert back.acc.dtype == ACC_DTYPE
    _same(stepped.state, back, but=(*NOT_KEPT_BEFORE, "dashpot_fx_n", "dashpot_fy_n"))
    assert all(np.isnan(back.acc[name][0]) for name in NOT_KEPT_BEFORE)
    assert back.acc["dashpot_fx_n"][0] == back.acc["dashpot_fy_n"][0] == 0.0

"""checkpoint.npz: the State written and read back (every field of State but its
scratch), under either spring law; the versions this code reads, and the one it
refuses."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import small_config

from lsmshock.io.checkpoint import (
    FORMAT_VERSION,
    NOT_KEPT_BEFORE,
    PAIR_LIST,
    V1_ACC,
    V4_ACC,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
    state_arrays,
    state_from_arrays,
)
from lsmshock.kernels.records import ACC_DTYPE, PairList
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation
from lsmshock.state import SCRATCH, SPIN, State

#: a tiny porous scene (~700 particles: the JIT-off lane steps it in pure Python) under
#: a flyer that breaks bonds within 200 steps
TINY = (
    "lattice.length_m=36e-6",
    "lattice.width_m=16e-6",
    "voids.diameter_m=3e-6",
    "voids.tolerance=0.01",
    "grains.size_m=5e-6",
    "loading.kind=flyer",
    "loading.flyer_thickness_m=8e-6",
    "loading.velocity_m_s=600",
)


def _stepped(*extra: str) -> Simulation:
    cfg = small_config(*TINY, *extra)
    sim = Simulation(build_sample(cfg)[0], cfg)
    sim.advance(200)
    assert sim.broken_counts()[0] > 0
    return sim


@pytest.fixture(scope="module")
def stepped():
    """The tiny scene under the seed law, stepped until bonds broke."""
    return _stepped()


@pytest.fixture(scope="module")
def spinning():
    """The same under the rotational law: θ, ω, the moments and the fracture ledger
    nonzero."""
    sim = _stepped("model.law=rotational")
    for name in SPIN:
        x = getattr(sim.state, name)
        assert x.shape == (sim.net.n,) and x.any(), name
    return sim


def _same(a: State, b: State, but=()):
    """``a`` and ``b`` equal bit for bit in every field of State but ``state.SCRATCH``
    (the accumulators but those named in ``but``); the pair list in what the checkpoint
    keeps of it (``PAIR_LIST`` and the grid; its outputs are the next pass's)."""
    fields = [f.name for f in dataclasses.fields(State) if f.name not in SCRATCH]
    assert "theta" in fields and "acc" in fields and "pairs" in fields  # the loop sees them
    for name in fields:
        x, y = getattr(a, name), getattr(b, name)
        if name == "acc":
            assert x.dtype == y.dtype == ACC_DTYPE
            for field in ACC_DTYPE.names:
                if field not in but:
                    assert np.array_equal(x[field], y[field]), field
        elif isinstance(x, PairList):
            for part in PAIR_LIST:
                assert np.array_equal(getattr(x, part), getattr(y, part)), part
            assert type(x.grid) is type(y.grid)
            for part, g, h in zip(x.grid._fields, x.grid, y.grid, strict=True):
                assert type(g) is type(h) and np.array_equal(g, h), f"grid.{part}"
        elif isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, name
            assert np.array_equal(x, y), name
        else:
            assert x == y, name


def resumed_alongside(sim, restored, steps: int):
    """A run restored from ``sim``'s own state and one restored from ``restored``, both
    stepped ``steps`` steps on: (the uninterrupted one, the resumed one)."""
    ahead, resumed = Simulation(sim.sample, sim.cfg), Simulation(sim.sample, sim.cfg)
    ahead.restore(sim.state.copy())
    resumed.restore(restored)
    ahead.advance(steps, keep_pairs=True)
    resumed.advance(steps, keep_pairs=True)
    return ahead, resumed


def test_a_checkpoint_holds_the_state_bit_for_bit(stepped, tmp_path):
    save_checkpoint(tmp_path / "c.npz", stepped.state, {"n_frames": 3}, with_stick=True)
    back, meta = load_checkpoint(tmp_path / "c.npz")
    _same(stepped.state, back)
    assert meta == {"n_frames": 3}
    assert not back.friction.any() and back.friction.shape == (stepped.net.n, 3)


def test_a_rotational_checkpoint_holds_the_spin_and_resumes_onto_the_same_trajectory(
    spinning, tmp_path
):
    """θ, ω, the moments and the fracture ledger come back bit for bit, and a run resumed
    from them steps as the uninterrupted one does."""
    save_checkpoint(tmp_path / "c.npz", spinning.state, {}, with_stick=False)
    back, _ = load_checkpoint(tmp_path / "c.npz")
    _same(spinning.state, back)
    ahead, resumed = resumed_alongside(spinning, back, 30)
    _same(ahead.state, resumed.state)
    assert resumed.state_sha256() == ahead.state_sha256()


def test_the_accumulators_are_format_4s():
    """records.ACC_DTYPE is what format 4 writes: a change to it (a field added,
    renamed, retyped or moved) is a new checkpoint format (FORMAT_VERSION + 1, with a
    reader for format 4 in io/checkpoint.py), so that old files stay readable."""
    assert FORMAT_VERSION == 4
    assert ACC_DTYPE.names == V4_ACC, "records.ACC_DTYPE changed: bump the checkpoint format"


def test_a_format_4_checkpoint_with_other_accumulators_is_refused(stepped):
    a = state_arrays(stepped.state, with_stick=False)
    fewer = np.zeros(1, np.dtype([(n, ACC_DTYPE[n]) for n in ACC_DTYPE.names[:-1]]))
    with pytest.raises(CheckpointError, match="c.npz: a format-4 checkpoint holds"):
        state_from_arrays(a | {"acc": fewer}, "c.npz")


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
    ahead, resumed = resumed_alongside(stepped, old, 40)
    assert resumed.state_sha256() == ahead.state_sha256()


#: format 2's accumulators: the first ten fields of records.ACC_DTYPE (its layout at
#: 1b07d33, V1_ACC's fields in another order)
V2_ACC_DTYPE = np.dtype([(name, ACC_DTYPE[name]) for name in ACC_DTYPE.names[:10]])


def _as_version_2(state) -> dict:
    """The arrays an lsmshock of format 2 wrote for ``state`` (seed law: no θ/ω arrays;
    the accumulators' ten fields of then)."""
    a = state_arrays(state, with_stick=False) | {"format_version": np.array(2)}
    assert not any(name in a for name in SPIN)
    acc = np.zeros(1, V2_ACC_DTYPE)
    for name in V2_ACC_DTYPE.names:
        acc[name] = state.acc[name]
    return a | {"acc": acc}


def test_version_2_is_read_and_resumes_onto_the_same_trajectory(stepped, tmp_path):
    assert set(V2_ACC_DTYPE.names) == set(V1_ACC)
    np.savez(tmp_path / "v2.npz", **_as_version_2(stepped.state), meta_n_frames=np.array(2))
    old, meta = load_checkpoint(tmp_path / "v2.npz")
    assert meta == {"n_frames": 2}
    new = {*NOT_KEPT_BEFORE, "dashpot_fx_n", "dashpot_fy_n", "last_dissipated_j"}
    assert new == set(ACC_DTYPE.names) - set(V2_ACC_DTYPE.names)
    _same(stepped.state, old, but=new)
    assert all(np.isnan(old.acc[name][0]) for name in NOT_KEPT_BEFORE)
    assert old.acc["dashpot_fx_n"][0] == old.acc["last_dissipated_j"][0] == 0.0
    ahead, resumed = resumed_alongside(stepped, old, 40)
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
    a = state_arrays(stepped.state, with_stick=False) | {"format_version": np.array(3)}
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

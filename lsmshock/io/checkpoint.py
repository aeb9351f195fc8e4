"""``checkpoint.npz``: the run's State at a chunk boundary, written atomically.

Format version 4 (``format_version`` = 4)::

    step ()  u, v, f (n, 2) f8  intact (n,) u1  acc (1,) records.ACC_DTYPE (= V4_ACC)
    slot_power, slot_energy (n,) f8  [stick (n, 6) f8: only under the spring friction]
    [theta, omega, moment, fracture (n,) f8: only under the rotational law]
    pairs_cand, pairs_offsets, pairs_partners, pairs_fast (i8)  pairs_ref (c, 2)
    pairs_half_skin2 (c,)  pairs_grid_scalars (4,) = (x0, cell_w, nx, ny)
    pairs_grid_start, pairs_grid_order (i8)
    meta_<name> () scalars of the run (frames written, wall time)

Every field of State is written but ``state.SCRATCH`` (the friction scratch, zero at
a step boundary) and the pair list's per-candidate outputs (power, energy, virial: the
next contact pass writes them), which a reader starts at zero.

The accumulators. Format 4 holds exactly the fields of ``V4_ACC`` (records.ACC_DTYPE
when format 4 was made); a change to ACC_DTYPE is a new format with its own reader
(tests/unit/test_checkpoint.py fails until ``V4_ACC`` and ACC_DTYPE agree). Before
format 4 the accumulator record grew without a new format number: format 2 was written
with the ten fields of ``V1_ACC``, format 3 with four layouts (those ten, then the
dashpot's impulse and last force added 2026-12-23, the released momentum 2026-12-23,
``last_dissipated_j`` 2026-12-24). So ``read_v2`` and ``read_v3`` read the stored
accumulators by field name and give each field the file lacks a default: NaN for the
momentum balance's (``NOT_KEPT_BEFORE``: unknown, so series.csv's balance says so
rather than being wrong), 0 for the others (the dashpot's last force and
``last_dissipated_j``: the next step sets them, so only the resumed run's first step
misses their half).

Version 3 is version 4 with those accumulators (``read_v3``); version 2 is version 3
without the rotational law's arrays (``read_v2``). Version 1 (no ``format_version``;
lsmshock up to 7f0f1b8) held ``acc`` as a float64 array of 10 indexed slots
(``V1_ACC``), and before that no pair list; ``read_v1`` reads both. A newer version
than this code knows is refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lsmshock.contact import with_outputs
from lsmshock.io.outdir import atomic_path
from lsmshock.kernels.records import cell_grid, new_accumulators
from lsmshock.state import SPIN, State

FORMAT_VERSION = 4
DYNAMIC = ("u", "v", "f", "intact", "slot_power", "slot_energy")
PAIR_LIST = ("cand", "offsets", "partners", "fast", "ref", "half_skin2")


class CheckpointError(ValueError):
    """A checkpoint this lsmshock cannot read."""


def state_arrays(state: State, with_stick: bool) -> dict[str, np.ndarray]:
    """The arrays of ``state`` under their version-4 names. ``with_stick``: carry the
    spring friction's stretches (all zero under the capped law: 48 bytes a particle
    that the checkpoint need not hold)."""
    out = {"format_version": np.array(FORMAT_VERSION), "step": np.array(state.step)}
    out |= {name: getattr(state, name) for name in DYNAMIC}
    out["acc"] = state.acc
    if with_stick:
        out["stick"] = state.stick
    if len(state.theta):
        out |= {name: getattr(state, name) for name in SPIN}
    if state.pairs is not None:
        p = state.pairs
        out |= {f"pairs_{name}": getattr(p, name) for name in PAIR_LIST}
        g = p.grid
        out["pairs_grid_scalars"] = np.array([g.x0, g.cell_w, g.nx, g.ny], float)
        out["pairs_grid_start"], out["pairs_grid_order"] = g.start, g.order
    return out


def save_checkpoint(path: str | Path, state: State, meta: dict, with_stick: bool) -> None:
    """Write ``state`` and the scalars ``meta`` (as 0-d arrays, prefixed ``meta_``)."""
    payload = state_arrays(state, with_stick)
    payload.update({f"meta_{k}": np.asarray(v) for k, v in meta.items()})
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **payload)


def load_checkpoint(path: str | Path) -> tuple[State, dict]:
    """(State, meta) of a checkpoint of any version this code reads."""
    with np.load(path) as z:
        arrays = {k: z[k].copy() for k in z.files if not k.startswith("meta_")}
        meta = {k[5:]: z[k].item() for k in z.files if k.startswith("meta_")}
    return state_from_arrays(arrays, str(path)), meta


def state_from_arrays(arrays: dict[str, np.ndarray], where: str = "checkpoint") -> State:
    """The State of ``state_arrays``' output, or of a version-1 checkpoint's arrays."""
    version = int(arrays["format_version"]) if "format_version" in arrays else 1
    readers = {1: read_v1, 2: read_v2, 3: read_v3, 4: read_v4}
    if version not in readers:
        raise CheckpointError(
            f"{where}: checkpoint format {version} is newer than this lsmshock reads "
            f"({FORMAT_VERSION}); resume it with the lsmshock that wrote it"
        )
    try:
        return readers[version](arrays)
    except CheckpointError as e:
        raise CheckpointError(f"{where}: {e}") from None


#: format 4's accumulator record, field by field (records.ACC_DTYPE when format 4 was
#: made: a change there is format 5, with a reader for this one)
V4_ACC = (
    "work_j",
    "dashpot_j",
    "friction_j",
    "impulse_x_n_s",
    "impulse_y_n_s",
    "drive_fx_n",
    "drive_fy_n",
    "broken_slots",
    "broken_at_build",
    "since_build",
    "dashpot_impulse_x_n_s",
    "dashpot_impulse_y_n_s",
    "dashpot_fx_n",
    "dashpot_fy_n",
    "released_momentum_x_kg_m_s",
    "released_momentum_y_kg_m_s",
    "last_dissipated_j",
)


def read_v4(a: dict[str, np.ndarray]) -> State:
    """Format 4: the accumulators exactly ``V4_ACC``, else the file is refused."""
    names = a["acc"].dtype.names
    if names != V4_ACC:
        raise CheckpointError(
            f"a format-4 checkpoint holds the accumulators {V4_ACC}, this one {names}: "
            f"not a checkpoint an lsmshock wrote"
        )
    return read_v3(a)


def read_v2(a: dict[str, np.ndarray]) -> State:
    """Format 2: the seed law's state; the accumulators by field name (``_accumulators``)."""
    n = len(a["u"])
    return State(
        step=int(a["step"]),
        **{name: a[name] for name in DYNAMIC},
        acc=_accumulators(a["acc"]),
        stick=a["stick"] if "stick" in a else np.zeros((n, 6)),
        pairs=_pairs(a),
    )


def read_v3(a: dict[str, np.ndarray]) -> State:
    """Format 3: format 2 and the rotational law's arrays (when the run had them)."""
    state = read_v2(a)
    if "theta" in a:
        for name in SPIN:
            setattr(state, name, a[name])
    return state


#: accumulators of the momentum balance that older checkpoints lack (read as NaN)
NOT_KEPT_BEFORE = (
    "dashpot_impulse_x_n_s",
    "dashpot_impulse_y_n_s",
    "released_momentum_x_kg_m_s",
    "released_momentum_y_kg_m_s",
)


def _accumulators(stored: np.ndarray) -> np.ndarray:
    """The accumulator record of this version from a stored one, by field name (formats
    2 and 3 grew fields; the module docstring): the fields it holds; the momentum
    balance's (``NOT_KEPT_BEFORE``), which older checkpoints lack, NaN (unknown:
    series.csv's balance then says so rather than being wrong), the dashpot's last force
    0, the last step's dissipation (``last_dissipated_j``, since 2026-12-24) 0: every
    step sets it, so only the rows of the resumed run's first step miss its half."""
    names = stored.dtype.names
    if names == new_accumulators().dtype.names:
        return stored
    acc = new_accumulators()
    for name in names:
        acc[name] = stored[name]
    for name in NOT_KEPT_BEFORE:
        if name not in names:
            acc[name] = np.nan
    return acc


# version 1's accumulator slots (kernels/integrate.py ACC_* up to 7f0f1b8)
V1_ACC = (
    "work_j",
    "dashpot_j",
    "friction_j",
    "broken_slots",
    "drive_fx_n",
    "since_build",
    "broken_at_build",
    "impulse_x_n_s",
    "impulse_y_n_s",
    "drive_fy_n",
)


def read_v1(a: dict[str, np.ndarray]) -> State:
    acc = new_accumulators()
    for k, name in enumerate(V1_ACC):
        acc[name] = a["acc"][k]
    for name in NOT_KEPT_BEFORE:  # not kept then
        acc[name] = np.nan
    return read_v2({**a, "acc": acc})


def _pairs(a: dict[str, np.ndarray]):
    if "pairs_cand" not in a:  # a version-1 checkpoint from before the pair list was kept
        return None
    x0, cell_w, nx, ny = a["pairs_grid_scalars"]
    grid = cell_grid(x0, cell_w, nx, ny, a["pairs_grid_start"], a["pairs_grid_order"])
    return with_outputs(
        *(a[f"pairs_{name}"] for name in ("cand", "offsets", "partners", "fast")),
        grid,
        a["pairs_ref"],
        a["pairs_half_skin2"],
    )

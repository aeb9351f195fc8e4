"""``checkpoint.npz``: the run's State at a chunk boundary, written atomically.

Format version 3 (``format_version`` = 3)::

    step ()  u, v, f (n, 2) f8  intact (n,) u1  acc (1,) records.ACC_DTYPE
    slot_power, slot_energy (n,) f8  [stick (n, 6) f8: only under the spring friction]
    [theta, omega, moment, fracture (n,) f8: only under the rotational law]
    pairs_cand, pairs_offsets, pairs_partners, pairs_fast (i8)  pairs_ref (c, 2)
    pairs_half_skin2 (c,)  pairs_grid_scalars (4,) = (x0, cell_w, nx, ny)
    pairs_grid_start, pairs_grid_order (i8)
    meta_<name> () scalars of the run (frames written, wall time)

Version 2 is version 3 without the rotational law's arrays (``read_v2``). Version 1
(no ``format_version``; lsmshock up to 7f0f1b8) held ``acc`` as a float64
array of 10 indexed slots, and before that no pair list; ``read_v1`` reads both. A
newer version than this code knows is refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lsmshock.contact import with_outputs
from lsmshock.io.outdir import atomic_path
from lsmshock.kernels.records import CellGrid, new_accumulators
from lsmshock.state import SPIN, State

FORMAT_VERSION = 3
DYNAMIC = ("u", "v", "f", "intact", "slot_power", "slot_energy")
PAIR_LIST = ("cand", "offsets", "partners", "fast", "ref", "half_skin2")


class CheckpointError(ValueError):
    """A checkpoint this lsmshock cannot read."""


def state_arrays(state: State, with_stick: bool) -> dict[str, np.ndarray]:
    """The arrays of ``state`` under their version-3 names. ``with_stick``: carry the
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
    readers = {1: read_v1, 2: read_v2, 3: read_v3}
    if version not in readers:
        raise CheckpointError(
            f"{where}: checkpoint format {version} is newer than this lsmshock reads "
            f"({FORMAT_VERSION}); resume it with the lsmshock that wrote it"
        )
    return readers[version](arrays)


def read_v2(a: dict[str, np.ndarray]) -> State:
    n = len(a["u"])
    return State(
        step=int(a["step"]),
        **{name: a[name] for name in DYNAMIC},
        acc=_accumulators(a["acc"]),
        stick=a["stick"] if "stick" in a else np.zeros((n, 6)),
        pairs=_pairs(a),
    )


def read_v3(a: dict[str, np.ndarray]) -> State:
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
    """The accumulator record of this version from a stored one: the fields it holds;
    the momentum balance's (``NOT_KEPT_BEFORE``), which older checkpoints lack, NaN
    (unknown: series.csv's balance then says so rather than being wrong), the dashpot's
    last force 0, the last step's dissipation (``last_dissipated_j``, since 2026-12-24) 0:
    every step sets it, so only the rows of the resumed run's first step miss its half."""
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
    x0, cell_w, nx, ny = (float(x) for x in a["pairs_grid_scalars"])
    grid = CellGrid(x0, cell_w, int(nx), int(ny), a["pairs_grid_start"], a["pairs_grid_order"])
    return with_outputs(
        *(a[f"pairs_{name}"] for name in ("cand", "offsets", "partners", "fast")),
        grid,
        a["pairs_ref"],
        a["pairs_half_skin2"],
    )

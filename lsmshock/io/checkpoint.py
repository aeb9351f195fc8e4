"""``checkpoint.npz``: the full solver state at a chunk boundary, written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lsmshock.io.outdir import atomic_path


def save_checkpoint(path: str | Path, state: dict[str, np.ndarray], meta: dict) -> None:
    """Write ``state`` arrays and scalar ``meta`` (as 0-d arrays, prefixed ``meta_``)."""
    payload = dict(state)
    payload.update({f"meta_{k}": np.asarray(v) for k, v in meta.items()})
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **payload)


def load_checkpoint(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    with np.load(path) as z:
        state = {k: z[k].copy() for k in z.files if not k.startswith("meta_")}
        meta = {k[5:]: z[k].item() for k in z.files if k.startswith("meta_")}
    return state, meta

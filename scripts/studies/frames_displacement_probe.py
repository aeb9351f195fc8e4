"""Would frames.h5 be smaller holding displacements u = x − x0 instead of positions?

    python scripts/studies/frames_displacement_probe.py RUN_DIR [--frames 5,20,40] [--json F]

For a few frames of RUN_DIR/frames.h5, the deflated bytes (gzip 1 + shuffle, one
component per chunk, the shipped storage) of the positions as stored and of u at a few
quanta (2⁻³³ m = 116 pm, float32's spacing of positions between 1 and 2 mm; 2⁻³⁶ m =
15 pm; 2⁻⁴⁰ m), as float32 and as int32 multiples, with x0 taken from frame 0 (the
reference lattice at t = 0). Each is written to an in-memory HDF5 file.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import h5py
import numpy as np

from lsmshock.io.frames_h5 import read_frame

ROWS = 1 << 19  # 2 MiB of float32 a chunk, as the shipped CHUNK_BYTES


def deflated(a: np.ndarray) -> int:
    """Bytes of (n, 2) ``a`` stored one component per chunk, gzip 1 + shuffle."""
    with h5py.File("probe.h5", "w", driver="core", backing_store=False) as f:
        rows = min(ROWS, a.shape[0])
        ds = f.create_dataset(
            "a", data=a[None], chunks=(1, rows, 1), compression="gzip",
            compression_opts=1, shuffle=True,
        )  # fmt: skip
        f.flush()
        return int(ds.id.get_storage_size())


def probe(frames: Path, ks: list[int]) -> dict:
    x0 = read_frame(frames, 0, ["position_m"])[2]["position_m"].astype(np.float64)
    out = {}
    for k in ks:
        _, t, a = read_frame(frames, k, ["position_m"])
        x = a["position_m"]
        u = x.astype(np.float64) - x0
        row = {"time_s": t, "position_float32": deflated(x)}
        for e in (33, 36, 40):
            m = np.round(u / 2.0**-e)
            row[f"u_2^-{e}_float32"] = deflated((m * 2.0**-e).astype(np.float32))
            row[f"u_2^-{e}_int32"] = deflated(m.astype(np.int32))
        out[f"frame_{k}"] = row
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--frames", default="5,20,40")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    rec = {"run_dir": args.run_dir.name}
    rec.update(probe(args.run_dir / "frames.h5", [int(k) for k in args.frames.split(",")]))
    text = json.dumps(rec, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

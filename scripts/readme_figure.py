"""The README's figure: one frame of a run's shock movie as a PNG.

    python scripts/readme_figure.py RUN_DIR [--time 2.4e-7] [--out docs/figures/pzt_9p3.png]

RUN_DIR must be analysed with its movie as a GIF (`lsmshock analyze RUN_DIR`, without
ffmpeg on PATH, or from `--movie` on a machine without it): the frame nearest to
``--time`` (s) of figures/shock.gif, whose frames are the run's stored frames in order
(frames.h5 /frames/time_s), is written as an optimised palette PNG.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import h5py
import numpy as np
from PIL import Image


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--time", type=float, default=2.4e-7, help="simulated time (s)")
    ap.add_argument("--out", type=Path, default=Path("docs/figures/pzt_9p3.png"))
    args = ap.parse_args()
    with h5py.File(args.run_dir / "frames.h5", "r") as f:
        n = int(f.attrs["n_frames"])
        times = np.asarray(f["frames/time_s"][:n])
    k = int(np.argmin(np.abs(times - args.time)))
    gif = Image.open(args.run_dir / "figures" / "shock.gif")
    if gif.n_frames != n:
        raise SystemExit(f"shock.gif has {gif.n_frames} frames, frames.h5 {n}: analyse again")
    gif.seek(k)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    gif.convert("RGB").quantize(colors=128).save(args.out, optimize=True)
    print(f"{args.out}: frame {k} at {times[k] * 1e9:.1f} ns, {args.out.stat().st_size} bytes")


if __name__ == "__main__":
    main()

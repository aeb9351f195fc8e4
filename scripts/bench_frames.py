"""Bytes and write time of a run's frames.h5 in two ways of storing it: every frame of
RUN_DIR/frames.h5 written again by ``FrameWriter`` into two files, alternating frame by
frame (the same sitting, the same data), with the largest difference of each field of
the second file from the first.

    python scripts/bench_frames.py RUN_DIR [--compare resolution|layout] [--out DIR]
                                   [--json F] [--set KEY=VALUE ...]

``--compare resolution`` (default): "plain" float32 against "quantised" at the
resolutions of ``[output]``, both in the shipped chunking. ``--compare layout``: both at
those resolutions, "interleaved" chunks (a particle's components together, the layout
before 2026-12-24) against "component" chunks (one component a chunk, shipped); their
values must be the same bits. The resolutions are the run's config's with ``--set`` on
top (for example ``--set output.stress_resolution_pa=1e5``). The values written are the
file's float32 ones, so a quantised field here is rounded from float32 where a run rounds
its float64 state (the same quantum; the sizes agree to the last percent). The two files
are left in ``--out`` (default: a temporary folder, removed) so that ``lsmshock analyze``
can be run on each (docs/performance.md, "Output size").
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from lsmshock.config import load_config
from lsmshock.frames import frame_fields
from lsmshock.io.frames_h5 import FrameWriter, field_specs, frame_count, iter_frames


def bench(run_dir: Path, out: Path, overrides: list[str], compare: str = "resolution") -> dict:
    cfg = load_config(run_dir / "config.toml", overrides)
    plain = field_specs(run_dir / "frames.h5")
    wanted = {name: f.spec for name, f in frame_fields(cfg).items()}
    quantised = {name: wanted.get(name, spec) for name, spec in plain.items()}
    plain = {name: spec.stored() for name, spec in plain.items()}
    if compare == "resolution":
        variants = {"plain": (plain, "component"), "quantised": (quantised, "component")}
    elif compare == "layout":
        variants = {
            "interleaved": (quantised, "interleaved"),
            "component": (quantised, "component"),
        }
    else:
        raise ValueError(f"--compare must be resolution or layout, not {compare!r}")
    first, second = variants
    with h5py.File(run_dir / "frames.h5", "r", locking=False) as f:
        n, attrs = int(f.attrs["n_particles"]), {
            k: v for k, v in f.attrs.items() if k not in ("format", "format_version",
                                                          "n_particles", "n_frames")
        }  # fmt: skip
    n_frames = frame_count(run_dir / "frames.h5")
    files = {which: out / f"{which}.h5" for which in variants}
    writers = {
        which: FrameWriter(files[which], n, specs, attrs, chunking=chunking)
        for which, (specs, chunking) in variants.items()
    }
    seconds = {which: 0.0 for which in variants}
    compared = quantised if compare == "layout" else {
        name: spec for name, spec in quantised.items() if spec.quantum > 0
    }  # fmt: skip
    error = {name: 0.0 for name in compared}
    try:
        for k, (step, t, arrays) in enumerate(iter_frames(run_dir / "frames.h5")):
            order = (first, second) if k % 2 == 0 else (second, first)
            for which in order:
                t0 = time.perf_counter()
                writers[which].append(step, t, arrays)
                seconds[which] += time.perf_counter() - t0
            print(f"\rframe {k + 1}/{n_frames}", end="", file=sys.stderr, flush=True)
    finally:
        for w in writers.values():
            w.close()
    print(file=sys.stderr)
    for k in range(n_frames):
        with h5py.File(files[first]) as fp, h5py.File(files[second]) as fq:
            for name in error:
                d = np.abs(fq[f"frames/{name}"][k].astype(float) - fp[f"frames/{name}"][k])
                error[name] = max(error[name], float(np.nanmax(d)))
    size = {which: path.stat().st_size for which, path in files.items()}
    per_field = {}
    for which, path in files.items():
        with h5py.File(path) as f:
            for name, ds in f["frames"].items():
                per_field.setdefault(name, {})[which] = ds.id.get_storage_size()
    return {
        "run_dir": str(run_dir),
        "n_particles": n,
        "n_frames": n_frames,
        "compare": compare,
        "overrides": overrides,
        "quanta": {name: quantised[name].quantum for name in quantised if quantised[name].quantum},
        "bytes": size,
        "size_ratio": size[second] / size[first],
        "write_s": seconds,
        "write_time_ratio": seconds[second] / seconds[first],
        "max_abs_error": error,
        "field_bytes": per_field,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--compare", choices=("resolution", "layout"), default="resolution")
    ap.add_argument("--out", type=Path, help="keep the two files here")
    ap.add_argument("--json", type=Path, help="also write the record here")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="bench_frames_"))
    out.mkdir(parents=True, exist_ok=True)
    try:
        rec = bench(args.run_dir, out, args.overrides, args.compare)
    finally:
        if args.out is None:
            shutil.rmtree(out, ignore_errors=True)
    text = json.dumps(rec, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

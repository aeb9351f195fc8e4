"""Benchmark ``lsmshock build-sample``: wall time and peak memory of a fresh process.

    python scripts/bench_build_sample.py [CONFIG] [--repeat N] [--set KEY=VALUE ...]

Each repeat runs the CLI in its own process (so the figures include start-up, imports
and writing sample.h5 / sample.png) and reads that child's peak RSS from wait4().
Prints one line per repeat and a JSON summary with the median.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one_run(config: str, sets: list[str], out: Path) -> tuple[float, float]:
    cmd = [
        sys.executable,
        "-m",
        "lsmshock.cli",
        "build-sample",
        config,
        "--out",
        str(out),
        "--overwrite",
    ]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"build-sample failed:\n{proc.stderr.read().decode()}")
    return wall, usage.ru_maxrss / 1024**2  # KiB -> GiB


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default=str(ROOT / "configs" / "pzt_9p3.toml"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    args = ap.parse_args()
    walls, mems = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            wall, mem = one_run(args.config, args.sets, Path(tmp) / "sample")
            walls.append(wall)
            mems.append(mem)
            print(f"repeat {i + 1}: {wall:.2f} s, peak {mem:.2f} GiB", file=sys.stderr)
        summary = json.loads((Path(tmp) / "sample" / "sample.json").read_text())
    print(
        json.dumps(
            {
                "config": args.config,
                "sets": args.sets,
                "repeats": args.repeat,
                "wall_s_median": statistics.median(walls),
                "peak_rss_gib_max": max(mems),
                **{
                    k: summary[k]
                    for k in (
                        "n_particles",
                        "n_sample_particles",
                        "n_bonds",
                        "porosity",
                        "n_voids",
                        "n_grains",
                        "gb_bond_fraction",
                    )
                },
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()

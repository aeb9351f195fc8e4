"""Two versions of lsmshock side by side: scripts/bench_solver.py of a baseline tree and of
this one, alternating, in one invocation (the machine's speed drifts by 2-3x between
minutes, so only interleaved timings compare).

    git worktree add /tmp/base <commit>
    python scripts/bench_ab.py /tmp/base --rounds 3 -- --sizes 1e6 --no-lammps --steps 100

Each round runs the baseline's bench_solver.py, then this tree's (the order flips every
round), each in its own process with its own Numba cache and the tree first on
PYTHONPATH. Prints one JSON record per (scene, size, threads): the bond-update rates of
both, the ratio this / baseline of each round, their median and range. Nothing else
should run meanwhile.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def run_tree(tree: Path, bench_args: list[str], cache: Path) -> list[dict]:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache))
    cmd = [sys.executable, str(tree / "scripts" / "bench_solver.py"), *bench_args]
    out = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True, check=True)
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    cut = argv.index("--") if "--" in argv else len(argv)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline", type=Path, help="a checkout of the version to compare with")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv[:cut])
    bench_args = argv[cut + 1 :]  # after "--": scripts/bench_solver.py's own arguments
    trees = {"baseline": args.baseline.resolve(), "this": HERE}
    rates: dict[tuple, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    with tempfile.TemporaryDirectory() as tmp:
        caches = {name: Path(tmp) / name for name in trees}
        for r in range(args.rounds):
            order = list(trees) if r % 2 == 0 else list(reversed(trees))
            for name in order:
                print(f"[bench_ab] round {r + 1}: {name}", file=sys.stderr, flush=True)
                for rec in run_tree(trees[name], bench_args, caches[name]):
                    if rec.get("kind") == "lsmshock":
                        key = (rec["scene"], rec["n_target"], rec["threads"])
                        rates[key][name].append(rec["bond_updates_per_s"])
    for (scene, n, threads), by in sorted(rates.items()):
        ratios = [t / b for t, b in zip(by["this"], by["baseline"], strict=True)]
        print(
            json.dumps(
                {
                    "scene": scene,
                    "n_target": n,
                    "threads": threads,
                    "baseline_per_s": by["baseline"],
                    "this_per_s": by["this"],
                    "ratio_median": statistics.median(ratios),
                    "ratio_min": min(ratios),
                    "ratio_max": max(ratios),
                }
            ),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

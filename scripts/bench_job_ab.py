"""A whole run of two versions of lsmshock side by side: `lsmshock run` of a baseline tree
and of this one, alternating, in one invocation, on the same config and overrides.

    git worktree add /tmp/base <commit>
    python scripts/bench_job_ab.py /tmp/base [--rounds 2] [--threads 2] [--json F] \
        -- configs/pzt_9p3.toml --set run.duration_s=3e-7

Each tree runs in its own process with its own Numba cache (warmed first by a 1 ns run
of the same scene, untimed) and the tree first on PYTHONPATH; the order flips every
round. Prints one JSON record per run (stepping seconds, wall seconds, bond-updates/s,
the final state's SHA-256) and a summary: the ratio baseline / this of the stepping time
per round (above 1: this tree is faster), their median, and whether both trees ended in
the same state. Nothing else should run meanwhile. The run directories are temporary
(``--keep DIR`` copies the last round's, e.g. for scripts/profile_state.py).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def run_tree(tree: Path, cache: Path, out: Path, threads: int, run_args: list[str]) -> dict:
    """One `lsmshock run` of ``tree``; its run.json."""
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache))
    cmd = [sys.executable, "-m", "lsmshock.cli", "run", *run_args]
    cmd += ["--threads", str(threads), "--out", str(out)]
    subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True, check=True)
    return json.loads((out / "run.json").read_text())


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    cut = argv.index("--") if "--" in argv else len(argv)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline", type=Path, help="a checkout of the version to compare with")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path, help="also write the records here (JSON lines)")
    ap.add_argument(
        "--keep",
        type=Path,
        help="copy the last round's run directories here (DIR/baseline, DIR/this)",
    )
    args = ap.parse_args(argv[:cut])
    run_args = argv[cut + 1 :]  # after "--": the config and `lsmshock run` options
    if not run_args:
        ap.error("give the config (and any --set) after --")
    trees = {"baseline": args.baseline.resolve(), "this": HERE}
    records = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, tree in trees.items():  # warm each tree's cache, untimed
            run_tree(tree, tmp / f"cache_{name}", tmp / f"warm_{name}", args.threads,
                     [*run_args, "--set", "run.duration_s=1e-9"])  # fmt: skip
        for r in range(args.rounds):
            order = list(trees) if r % 2 == 0 else list(reversed(trees))
            for name in order:
                out = tmp / f"run_{name}_{r}"
                info = run_tree(trees[name], tmp / f"cache_{name}", out, args.threads, run_args)
                rec = {
                    "tree": name,
                    "round": r,
                    "commit": _commit(trees[name]),
                    "threads": args.threads,
                    "args": run_args,
                    "stepping_s": info["stepping_s"],
                    "wall_s": info["wall_s"],
                    "bond_updates_per_s": info["bond_updates_per_s"],
                    "state_sha256": info["state_sha256"],
                }
                print(json.dumps(rec), flush=True)
                records.append(rec)
                if args.keep and r == args.rounds - 1:
                    shutil.copytree(out, args.keep / name, dirs_exist_ok=True)
    by = {(rec["tree"], rec["round"]): rec for rec in records}
    ratios = [
        by["baseline", r]["stepping_s"] / by["this", r]["stepping_s"] for r in range(args.rounds)
    ]
    summary = {
        "summary": "baseline stepping_s / this stepping_s",
        "ratios": ratios,
        "median": statistics.median(ratios),
        "same_state": len({rec["state_sha256"] for rec in records}) == 1,
    }
    print(json.dumps(summary), flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            for rec in [*records, summary]:
                fh.write(json.dumps(rec) + "\n")
    return 0


def _commit(tree: Path) -> str:
    out = subprocess.run(
        ["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    )
    return out.stdout.strip() or "?"


if __name__ == "__main__":
    raise SystemExit(main())

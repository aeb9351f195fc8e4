"""How a run shares the machine: configs/small.toml stepped alone and two copies side by
side, each on ``--threads`` threads, with libgomp's barriers spinning (OMP_WAIT_POLICY
unset, libgomp's default, as before lsmshock/threads.py) and sleeping (PASSIVE, the
package's default).

    python scripts/bench_contention.py [--steps 2000] [--threads 2] [--rounds 2] \
        [--partner copy|busy]

Each measurement is a fresh process (the policy is read when libgomp loads) that builds
the sample, compiles with a 20-step advance, then times ``sim.advance(steps)``. Prints one
JSON record per (policy, alone | pair, round): the wall time and steps/s of each process,
and at the end the share per policy, the median of (pair rate / alone rate of the same
round): 0.5 is a fair split of the cores, below it the runs hurt each other. The state
hash of every process is printed too: the policy must not change the result. Nothing
else should run meanwhile. ``--partner busy`` puts one single-threaded busy loop (a Python
process spinning on the clock, the load of any other program) beside one run instead of
a second copy: the run's fair share is then (cores − 1) / cores of its rate alone when it
uses all the cores, 0.5 here.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
POLICIES = ("spin", "passive")

CHILD = """
import json, os, sys, time
import lsmshock  # sets OMP_WAIT_POLICY=PASSIVE unless set
if sys.argv[1] == "spin":
    os.environ.pop("OMP_WAIT_POLICY")  # libgomp is not loaded yet: its default applies
from lsmshock.config import load_config
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation
from lsmshock.threads import use_threads
use_threads(int(sys.argv[3]))
cfg = load_config(sys.argv[4], [])
sim = Simulation(build_sample(cfg)[0], cfg)
sim.advance(20)
t0 = time.perf_counter()
sim.advance(int(sys.argv[2]))
wall = time.perf_counter() - t0
print(json.dumps({"wall_s": wall, "steps_per_s": int(sys.argv[2]) / wall,
                  "policy_env": os.environ.get("OMP_WAIT_POLICY"), "sha": sim.state_sha256()}))
"""


def launch(policy: str, steps: int, threads: int, config: Path) -> subprocess.Popen:
    env = dict(os.environ)
    env.pop("OMP_WAIT_POLICY", None)
    cmd = [sys.executable, "-c", CHILD, policy, str(steps), str(threads), str(config)]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True)


BUSY = "import time\nwhile True:\n    time.perf_counter()\n"


def beside_busy(policy: str, steps: int, threads: int, config: Path) -> list[dict]:
    """One run beside a busy loop on one core, the loop started first and killed after."""
    busy = subprocess.Popen([sys.executable, "-c", BUSY])
    try:
        return collect([launch(policy, steps, threads, config)])
    finally:
        busy.kill()
        busy.wait()


def collect(procs: list[subprocess.Popen]) -> list[dict]:
    out = []
    for p in procs:
        stdout, _ = p.communicate()
        if p.returncode != 0:
            raise SystemExit(f"a child failed with exit code {p.returncode}")
        out.append(json.loads(stdout.strip().splitlines()[-1]))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "small.toml")
    ap.add_argument(
        "--partner", choices=["copy", "busy"], default="copy",
        help="what runs beside: a second copy of the run, or a 1-thread busy loop",
    )  # fmt: skip
    args = ap.parse_args()
    shares: dict[str, list[float]] = defaultdict(list)
    hashes = set()
    for r in range(args.rounds):
        order = POLICIES if r % 2 == 0 else POLICIES[::-1]
        for policy in order:
            (alone,) = collect([launch(policy, args.steps, args.threads, args.config)])
            if args.partner == "busy":
                pair = beside_busy(policy, args.steps, args.threads, args.config)
            else:
                pair = [launch(policy, args.steps, args.threads, args.config) for _ in "ab"]
                pair = collect(pair)
            for mode, recs in (("alone", [alone]), ("pair", pair)):
                hashes.update(rec.pop("sha") for rec in recs)
                print(json.dumps({"policy": policy, "mode": mode, "round": r + 1, "runs": recs}))
            shares[policy] += [rec["steps_per_s"] / alone["steps_per_s"] for rec in pair]
    summary = {
        p: {"share_median": statistics.median(s), "share_min": min(s)} for p, s in shares.items()
    }
    print(
        json.dumps(
            {
                "summary": summary,
                "threads": args.threads,
                "steps": args.steps,
                "partner": args.partner,
                "distinct_state_hashes": len(hashes),
            }
        )
    )
    return 0 if len(hashes) == 1 else 1


if __name__ == "__main__":
    sys.exit(main())

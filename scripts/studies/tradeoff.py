"""The speed-accuracy trade of the 9.3 % scene: one knob at a time against a fine reference.

Each variant is ``lsmshock run`` + ``lsmshock analyze`` in a fresh process under
``/usr/bin/time`` (wall seconds and peak memory of the run), on ``configs/pzt_9p3.toml``
narrowed to ``--width`` and shortened to ``--duration`` (stated in the output). The
reference is the finest setting: l = 1 µm, dt = 0.2 x the bound, a momentum trap long
enough that nothing comes back inside the run (docs/model.md §6), friction 0.3, frames every
``--frame`` s. The variants change one knob each:

- lattice spacing 2 and 4 µm (voids, grains, flyer in physical units; the bond
  thresholds follow from the fracture energies, U_s = G_c l t / 2 with t = l, docs/model.md §4);
- dt safety 0.5 and 0.9 of the bound;
- an absorbing right end instead of the trap;
- friction off;
- the friction cap's time at 0.2 x the bound instead of 0.9 x (stronger friction at low
  slip, closer to Coulomb: the law the reference step had when the cap followed dt);
- frames twice as far apart (the front fits see fewer points): the physics is the same,
  only the chunks differ, so its differences are the floor of what a change can show.

Two rows combine knobs: ``quick_look`` and ``production``, the README's recommended
settings below the reference; they run only when ``--only`` names them.

(One state precision is offered, float64, so there is no precision knob.) Cost: wall
seconds, bond-updates (bonds x steps) and peak memory of the run. Error: relative
difference from the reference in the precursor and deformation-wave speeds, the HEL, the
Hugoniot stress, the shielded length and the mean damage (None where either run has no
value). Writes ``tradeoff.csv`` and ``tradeoff.png`` (error against cost) into ``--out``.

    python scripts/studies/tradeoff.py                         # 0.12 mm wide, 300 ns: ~1 h here
    python scripts/studies/tradeoff.py --quick                 # the small scene: ~1 min
    python scripts/studies/tradeoff.py --only reference dt_0.9 # some variants
    python scripts/studies/tradeoff.py --only quick_look production --out runs/tradeoff_rec
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from lsmshock.tradeoff import METRICS, errors, recommended, variants

ROOT = Path(__file__).resolve().parents[2]


def base_sets(args) -> tuple[list[str], float]:
    """The config and --set arguments shared by every variant, and the trap length."""
    c_l = 7220.0  # docs/model.md §9, plane stress
    if args.quick:
        config, length = ROOT / "configs" / "small.toml", 150e-6
        sets = [f"run.duration_s={args.duration:g}"]
    else:
        config, length = ROOT / "configs" / "pzt_9p3.toml", 1.6e-3
        sets = [f"lattice.width_m={args.width:g}", f"run.duration_s={args.duration:g}"]
        sets += [f"loading.flyer_thickness_m={args.flyer:g}", "voids.tolerance=0.006"]
        # the 300 m/s dense flyer these figures were made with (the config: its pulse)
        sets += ["loading.kind=flyer", "loading.pulse_duration_s=0", "loading.velocity_m_s=300"]
        sets += ["run.dt_safety=0.2"]  # the finest step, whatever the shipped config uses
    # a trap the wave cannot cross and come back from inside the run
    trap = max(0.0, (c_l * args.duration - length) / 2) + 20e-6
    sets += [f"loading.trap_length_m={trap:.4g}", 'loading.right_boundary="free"']
    sets += [f"output.frame_interval_s={args.frame:g}", "analysis.ovito=false"]
    return [str(config), *[s for x in sets for s in ("--set", x)]], trap


def warm_up(base: list[str], out: Path, threads: int) -> None:
    """One untimed run of a few steps, so that no variant's wall time holds Numba's compile.

    (The kernels are cached on disk under NUMBA_CACHE_DIR; every variant shares their types.)
    """
    cmd = [
        "lsmshock",
        "run",
        *base,
        "--set",
        "run.duration_s=2e-10",
        "--out",
        str(out / "_warm_up"),
    ]
    cmd += ["--overwrite", "--threads", str(threads)]
    subprocess.run(cmd, check=True, capture_output=True)


def run_variant(name: str, sets: list[str], base: list[str], out: Path, threads: int) -> dict:
    d = out / name
    set_args = [s for x in sets for s in ("--set", x)]
    cmd = ["lsmshock", "run", *base, *set_args, "--out", str(d), "--overwrite"]
    cmd += ["--threads", str(threads)]
    timing = out / f"{name}.time"
    t0 = time.perf_counter()
    res = subprocess.run(
        ["/usr/bin/time", "-f", "%e %M", "-o", str(timing), *cmd], capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        print(res.stderr[-2000:], file=sys.stderr)
        return {"variant": name, "status": f"run failed ({res.returncode})", "wall_s": wall}
    subprocess.run(["lsmshock", "analyze", str(d), "--no-figures"], check=True, capture_output=True)
    info = json.loads((d / "run.json").read_text())
    summary = json.loads((d / "analysis" / "summary.json").read_text())
    _, peak_kb = timing.read_text().split()[-2:]
    row = {
        "variant": name,
        "overrides": " ".join(sets),
        "status": info["status"],
        "particles": info["particles"],
        "steps": info["steps_total"],
        "wall_s": info["wall_s"],
        "bond_updates": info["bonds"] * info["steps_total"],
        "peak_memory_gib": int(peak_kb) / 2**20,
        "loadavg_1min": os.getloadavg()[0],  # a busy machine inflates wall_s
    }
    for key, (where, k) in METRICS.items():
        row[key] = (summary["waves"] if where == "waves" else summary).get(k)
    return row


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="the small scene (configs/small.toml)")
    p.add_argument("--width", type=float, default=1.2e-4, help="sample width (m)")
    p.add_argument("--duration", type=float, default=3e-7, help="simulated time (s)")
    p.add_argument("--flyer", type=float, default=5e-4, help="flyer thickness (m)")
    p.add_argument("--frame", type=float, default=1e-8, help="reference frame interval (s)")
    p.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=Path, default=ROOT / "runs" / "tradeoff")
    p.add_argument("--only", nargs="*", help="variant names (default: all)")
    args = p.parse_args()
    if args.quick:
        args.duration = min(args.duration, 3e-8)
        args.frame = min(args.frame, 5e-9)
    base, trap = base_sets(args)
    args.out.mkdir(parents=True, exist_ok=True)
    todo = variants(args.frame)
    if args.only:  # the recommended rows run only when named
        every = todo | recommended(args.frame)
        todo = {k: v for k, v in every.items() if k in args.only or k == "reference"}
    warm_up(base, args.out, args.threads)
    rows = []
    for name, sets in todo.items():
        print(f"== {name}: {' '.join(sets) or '(reference)'}", file=sys.stderr, flush=True)
        rows.append(run_variant(name, sets, base, args.out, args.threads))
        print(f"   {rows[-1]}", file=sys.stderr, flush=True)
    table = errors(pd.DataFrame(rows))
    table.insert(
        1,
        "scene",
        f"{'small (its own width)' if args.quick else f'pzt_9p3 width {args.width:g} m'}, "
        f"{args.duration:g} s, trap {trap:.3g} m",
    )
    table.to_csv(args.out / "tradeoff.csv", index=False, float_format="%.6g")
    from lsmshock import plots

    plots.save(plots.tradeoff_figure(table, list(METRICS)), args.out / "tradeoff.png")
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(
            table[
                [
                    "variant",
                    "cost_vs_reference",
                    "peak_memory_gib",
                    "max_error",
                    *[f"err_{k}" for k in METRICS],
                ]
            ].to_string(index=False)
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

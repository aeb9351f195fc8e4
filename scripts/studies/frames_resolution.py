"""Does storing frames at the default resolutions change what `lsmshock analyze` reports?

    python scripts/studies/frames_resolution.py RUN_DIR WORK_DIR [--json F] [--set KEY=VALUE ...]

RUN_DIR is a run made with plain float32 frames (``--set output.velocity_resolution_m_s=0
--set output.stress_resolution_pa=0 --set output.rotation_resolution_rad=0``), or any run:
"plain" is then its frames as they are, and the comparison is against them.
scripts/bench_frames.py writes its frames again, as they are and at the resolutions of
``[output]``'s defaults of 2026-12-22 (or at those the ``--set`` options give, on top of
the run's config), into WORK_DIR (bytes and write time, alternating frame by
frame); WORK_DIR/plain and WORK_DIR/quantised are then the run directory with the one
frames file or the other (the other files linked), each analysed by ``lsmshock analyze --no-figures
--no-movie``; the record holds the benchmark's figures and every number of
summary.json and waves.json that differs between the two analyses, with both values, and
the scatter of σyy and vx between neighbouring shocked particles (``scatter``), which a
resolution is to be read against.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
import numpy as np  # noqa: E402
from bench_frames import bench  # noqa: E402

from lsmshock.io.frames_h5 import frame_count, read_frame  # noqa: E402

DEFAULTS = [  # [output]'s defaults (stress 1 MPa since 2026-12-24, 10 kPa before)
    "output.velocity_resolution_m_s=0.01",
    "output.stress_resolution_pa=1e6",
    "output.rotation_resolution_rad=1e-6",
]
SHOCKED_PA = 0.5e9  # |σyy| above this: the shocked material whose scatter is measured


def scatter(frames: Path) -> dict:
    """The particle-to-particle scatter that a resolution is to be read against: in the
    middle and the last frame, the rms difference of σyy and of vx between consecutive
    particles of a row (index neighbours) where both are shocked (|σyy| > SHOCKED_PA)."""
    out = {}
    n_frames = frame_count(frames)
    for k in (n_frames // 2, n_frames - 1):
        _, t, a = read_frame(frames, k, ["stress_pa", "velocity_m_s"])
        syy, vx = a["stress_pa"][:, 1].astype(float), a["velocity_m_s"][:, 0].astype(float)
        both = (np.abs(syy[1:]) > SHOCKED_PA) & (np.abs(syy[:-1]) > SHOCKED_PA)
        out[f"frame_{k}"] = {
            "time_s": t,
            "shocked_pairs": int(both.sum()),
            "syy_rms_difference_pa": float(np.sqrt(np.mean(np.diff(syy)[both] ** 2))),
            "vx_rms_difference_m_s": float(np.sqrt(np.mean(np.diff(vx)[both] ** 2))),
        }
    return out


def twin(run_dir: Path, frames: Path, out: Path) -> Path:
    """``out``: a run directory whose files link to ``run_dir``'s, with ``frames`` as its
    frames.h5 (analysis/ and figures/ left out: analyze writes them afresh)."""
    out.mkdir(parents=True, exist_ok=True)
    for f in run_dir.iterdir():
        if f.is_file() and f.name not in ("frames.h5",) and not (out / f.name).exists():
            os.symlink(f.resolve(), out / f.name)
    if not (out / "frames.h5").exists():
        os.symlink(frames.resolve(), out / "frames.h5")
    return out


def leaves(d, prefix=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from leaves(v, f"{prefix}{k}.")
    elif isinstance(d, list):
        for k, v in enumerate(d):
            yield from leaves(v, f"{prefix}{k}.")
    else:
        yield prefix[:-1], d


def differences(a: Path, b: Path) -> dict:
    out = {}
    for name in ("summary.json", "waves.json"):
        da = dict(leaves(json.loads((a / "analysis" / name).read_text())))
        db = dict(leaves(json.loads((b / "analysis" / name).read_text())))
        for key in sorted(da.keys() | db.keys()):
            if da.get(key) != db.get(key):
                out[f"{name}:{key}"] = [da.get(key), db.get(key)]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("work_dir", type=Path)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    args.work_dir.mkdir(parents=True, exist_ok=True)
    rec = bench(args.run_dir, args.work_dir, args.overrides or DEFAULTS)
    rec.pop("field_bytes", None)
    runs = {}
    for which in ("plain", "quantised"):
        runs[which] = twin(args.run_dir, args.work_dir / f"{which}.h5", args.work_dir / which)
        cmd = ["lsmshock", "analyze", str(runs[which]), "--no-figures", "--no-movie"]
        subprocess.run(cmd, check=True)
    rec["run_dir"] = args.run_dir.name
    rec["analysis_differences"] = differences(runs["plain"], runs["quantised"])
    rec["scatter"] = scatter(args.run_dir / "frames.h5")
    text = json.dumps(rec, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

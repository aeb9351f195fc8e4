"""Where a run's energy ledger jumped: the largest one-row change of
``unaccounted_energy_j`` in series.csv, and the particles whose kinetic energy (translation
and spin) rose most between the frames that bracket it.

    python scripts/studies/ledger_burst.py RUN_DIR [--top 10] [--json F]

Prints one JSON record: the jump (J) and its time (ns), the kinetic energy before and after
that row, the two frames used, and for each of the ``--top`` particles its index, gain (J,
translational and spin), reference position and position in both frames (µm) and whether
it is a sample particle or a driven (piston) one (reference x < 0); and the ledger at
every 100 ns (``unaccounted_energy_j`` over the energy put in). Reads the run directory
only (series.csv, frames.h5, network.h5).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import h5py
import numpy as np
import pandas as pd


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    s = pd.read_csv(args.run / "series.csv")
    jump = s.unaccounted_energy_j.diff()
    row = int(jump.abs().idxmax())
    t_ns = s.time_s.to_numpy() * 1e9
    with h5py.File(args.run / "network.h5") as net:
        ref = net["reference_m"][:]
        mass, inertia = float(net.attrs["mass_kg"]), float(net.attrs["inertia_kg_m2"])
    with h5py.File(args.run / "frames.h5") as h5:
        fr = h5["frames"]
        ft = fr["time_s"][:] * 1e9
        before = int(np.searchsorted(ft, t_ns[row - 1], side="right") - 1)
        after = min(before + 1, len(ft) - 1)
        gains = []
        for k in (before, after):
            v = fr["velocity_m_s"][k].astype(float)
            w = fr["angular_velocity_rad_s"][k].astype(float) if inertia > 0 else 0 * v[:, 0]
            gains.append((0.5 * mass * (v * v).sum(1), 0.5 * inertia * w * w))
        x0, x1 = fr["position_m"][before], fr["position_m"][after]
    d_trans = gains[1][0] - gains[0][0]
    d_spin = gains[1][1] - gains[0][1]
    order = np.argsort(-(d_trans + d_spin))[: args.top]
    put_in = s.work_done_j + s.initial_kinetic_energy_j
    every = [int(np.searchsorted(t_ns, t)) for t in np.arange(100.0, t_ns[-1] + 1e-6, 100.0)]
    rec = {
        "run": str(args.run),
        "unaccounted_of_input_every_100ns": [
            [round(float(t_ns[k]), 1), float(s.unaccounted_energy_j[k] / put_in[k])]
            for k in every
            if k < len(s)
        ],
        "jump_j": float(jump.iloc[row]),
        "jump_between_ns": [float(t_ns[row - 1]), float(t_ns[row])],
        "kinetic_energy_j": s.kinetic_energy_j.iloc[row - 1 : row + 1].astype(float).tolist(),
        "frames_ns": [float(ft[before]), float(ft[after])],
        "kinetic_gain_frames_j": float((d_trans + d_spin).sum()),
        "top_gain_j": float((d_trans + d_spin)[order].sum()),
        "particles": [
            {
                "index": int(k),
                "gain_translation_j": float(d_trans[k]),
                "gain_spin_j": float(d_spin[k]),
                "reference_um": (ref[k] * 1e6).round(2).tolist(),
                "before_um": (x0[k] * 1e6).round(2).tolist(),
                "after_um": (x1[k] * 1e6).round(2).tolist(),
                "driven_region": bool(ref[k, 0] < 0),
            }
            for k in order
        ],
    }
    text = json.dumps(rec)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The figures of docs/reproduction.md's series tables, from analysed run directories.

    python scripts/studies/reproduction_table.py RUN_DIR [RUN_DIR ...] > table.csv

One row per run directory (each analysed by ``lsmshock analyze``): the swept keys (width,
porosity, seed, spring law, friction law, loading kind), then what the tables quote:
the impulse the drive put into the sample by the end of the pulse (momentum_x of
series.csv at ``loading.pulse_duration_s`` over the sample's cross-section W t, Pa s),
the shielded length, voids collapsed of voids, the mean damage, where and when the SFS
front stopped, the shielded boundary minus that stop, the energy left unaccounted at the
end (of the work in plus the initial kinetic energy), the wall time, and the x momentum
left unaccounted at the end (series.csv's ``unaccounted_momentum_x_kg_m_s``) over the
impulse to the end of the pulse (empty for runs from before that column), and the
rotational law's shear weight w of the break criterion (empty for the seed law).
docs/results/reproduction.csv holds these columns for the runs the page quotes.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import pandas as pd

from lsmshock.config import load_config

COLUMNS = [
    "run", "width_m", "porosity", "seed", "law", "friction_law", "loading",
    "impulse_pa_s", "shielded_length_m", "n_collapsed", "n_voids", "mean_damage",
    "sfs_stop_x0_m", "sfs_stop_time_s", "boundary_minus_sfs_stop_m",
    "unaccounted_fraction", "wall_s", "momentum_unaccounted_fraction", "break_shear_weight",
]  # fmt: skip


def row(run: Path) -> dict:
    """The table's figures of one analysed run directory."""
    cfg = load_config(run / "config.toml")
    summary = json.loads((run / "analysis" / "summary.json").read_text())
    series = pd.read_csv(run / "series.csv")
    status = json.loads((run / "run.json").read_text())
    area = cfg.lattice.width_m * cfg.thickness_m
    tau = cfg.loading.pulse_duration_s or float(series["time_s"].iloc[-1])
    at_tau = series.iloc[(series["time_s"] - tau).abs().argmin()]
    end = series.iloc[-1]
    energy_in = end["work_done_j"] + end["initial_kinetic_energy_j"]
    waves = summary.get("waves", {})
    return {
        "run": run.name,
        "width_m": cfg.lattice.width_m,
        "porosity": round(float(summary.get("porosity", cfg.voids.porosity)), 4),
        "seed": cfg.seed,
        "law": cfg.model.law,
        "friction_law": cfg.contact.friction_law,
        "loading": cfg.loading.kind,
        "impulse_pa_s": round(float(at_tau["momentum_x_kg_m_s"]) / area, 1),
        "shielded_length_m": summary.get("shielded_length_m"),
        "n_collapsed": summary.get("n_collapsed"),
        "n_voids": summary.get("n_voids"),
        "mean_damage": round(float(summary["mean_damage"]), 3),
        "sfs_stop_x0_m": waves.get("sfs_stop_x0_m"),
        "sfs_stop_time_s": waves.get("sfs_stop_time_s"),
        "boundary_minus_sfs_stop_m": summary.get("boundary_minus_sfs_stop_m"),
        "unaccounted_fraction": round(float(end["unaccounted_energy_j"]) / energy_in, 4),
        "wall_s": round(float(status.get("wall_s", float("nan"))), 1),
        "momentum_unaccounted_fraction": _momentum_error(end, at_tau),
        "break_shear_weight": cfg.model.break_shear_weight
        if cfg.model.law == "rotational"
        else None,
    }


def _momentum_error(end, at_tau) -> float | None:
    """series.csv's unaccounted x momentum at the end over the impulse to the end of the
    pulse (None for runs from before the column)."""
    if "unaccounted_momentum_x_kg_m_s" not in end:
        return None
    return float(f"{float(end['unaccounted_momentum_x_kg_m_s']) / at_tau['momentum_x_kg_m_s']:.3g}")


def main(argv: list[str]) -> None:
    out = csv.DictWriter(sys.stdout, COLUMNS, lineterminator="\n")
    out.writeheader()
    for path in argv:
        out.writerow(row(Path(path)))


if __name__ == "__main__":
    main(sys.argv[1:])

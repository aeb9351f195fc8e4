"""The seed-aggregated table of a porosity sweep, for docs/reproduction.md and docs/sweeps.md.

    python scripts/studies/sweep_table.py SWEEP_DIR/comparison/aggregate.csv \
        [--csv docs/results/reproduction_sweep_aggregate.csv]

Reads the aggregate that ``lsmshock sweep ... --analyze`` writes (a row per porosity:
mean, std, min, max over the seeds of every summary figure, lsmshock/sweep/aggregate.py)
and prints, per porosity, the figures the source's Fig. 12 is about as a Markdown table:
the shielded length mean ± standard deviation (min-max) in mm, the shield ratio, the
voids collapsed of the voids, the mean damage, the precursor speed and the HEL. With
``--csv`` the same figures (in SI units, unrounded) go to a small CSV to commit.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

#: (aggregate.csv figure, header, scale, format) of each column of the table
FIGURES = [
    ("shielded_length_m", "shielded (mm)", 1e3, "{:.2f}"),
    ("shield_ratio", "shield ratio", 1.0, "{:.2f}"),
    ("n_collapsed", "voids collapsed", 1.0, "{:.1f}"),
    ("mean_damage", "mean damage", 1.0, "{:.3f}"),
    ("waves.precursor_speed_m_s", "precursor (m/s)", 1.0, "{:.0f}"),
    ("waves.hel_pa", "HEL (GPa)", 1e-9, "{:.2f}"),
]
KEY = "voids.porosity"
STATS = ("mean", "std", "min", "max")


def cell(row: pd.Series, name: str, scale: float, fmt: str) -> str:
    """The cell of one figure, scaled: mean ± std (min-max), the mean alone for one seed."""
    mean = row.get(f"{name}_mean")
    if mean is None or pd.isna(mean):
        return "—"
    text = fmt.format(mean * scale)
    std = row.get(f"{name}_std")
    if std is not None and not pd.isna(std):
        lo, hi = row[f"{name}_min"] * scale, row[f"{name}_max"] * scale
        text += f" ± {fmt.format(std * scale)} ({fmt.format(lo)}-{fmt.format(hi)})"
    return text


def markdown(agg: pd.DataFrame) -> str:
    head = ["porosity", "seeds", *(h for _, h, _, _ in FIGURES)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, row in agg.sort_values(KEY).iterrows():
        voids = row.get("n_voids_mean")
        cells = [f"{row[KEY] * 100:g} %", str(row.get("seed_values", int(row["n"])))]
        for name, _, scale, fmt in FIGURES:
            text = cell(row, name, scale, fmt)
            if name == "n_collapsed" and voids is not None and not pd.isna(voids):
                text += f" of {voids:.0f}"
            cells.append(text)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("aggregate", type=Path, help="a sweep's comparison/aggregate.csv")
    ap.add_argument("--csv", type=Path, help="write the table's figures here")
    args = ap.parse_args()
    agg = pd.read_csv(args.aggregate)
    print(markdown(agg))
    if args.csv:
        names = ["n_voids", *(name for name, _, _, _ in FIGURES)]
        cols = [KEY, "n", "seed_values"]
        cols += [f"{n}_{s}" for n in names for s in STATS if f"{n}_{s}" in agg]
        agg[[c for c in cols if c in agg]].sort_values(KEY).to_csv(
            args.csv, index=False, float_format="%.6g"
        )


if __name__ == "__main__":
    main()

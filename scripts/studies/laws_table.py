"""The two spring laws side by side: docs/rotational-law.md's table from the CSV that
scripts/studies/reproduction_table.py writes of both laws' run directories.

    python scripts/studies/laws_table.py docs/results/laws_side_by_side.csv

Prints a Markdown table, one row per (porosity, seed, law, shear weight), seed law first,
then for each law the mean ± standard deviation over the seeds of every porosity run at
more than one seed. Columns: impulse to the end of the pulse (Pa s), shielded length
(mm), voids collapsed / voids, mean damage, the SFS front's stop (mm, ns), the shielded
boundary − that stop (mm), the energy unaccounted at the end (of the work in plus the
initial kinetic energy) and the x momentum unaccounted over the impulse (series.csv's
``unaccounted_momentum_x_kg_m_s``), the wall time of the run (1 thread).
"""

from __future__ import annotations

import sys

import pandas as pd

HEAD = (
    "| porosity | seed | law | impulse (Pa s) | shielded (mm) | voids collapsed | mean damage "
    "| SFS front stops | boundary − stop | energy unaccounted | momentum unaccounted | wall |"
)
STATS = ["impulse_pa_s", "shielded_mm", "n_collapsed", "mean_damage"]  # then the energy, in %


def law_name(row) -> str:
    if row.law == "seed":
        return "seed"
    return f"rotational, w = {row.break_shear_weight:g}"


def mm(x) -> str:
    return "" if pd.isna(x) else f"{1e3 * x:.2g}".rstrip(".")


def percent(x, digits=2) -> str:
    if pd.isna(x):
        return ""
    if abs(x) >= 1e-6:
        return f"{100 * x:.{digits}f} %"
    return f"{x:.1e}".replace("-", "−", 1) if x < 0 else f"+{x:.1e}"  # round-off: a ratio


def rows_md(t: pd.DataFrame) -> list[str]:
    out = [HEAD, "|" + "|".join(["---"] * (HEAD.count("|") - 1)) + "|"]
    for r in t.itertuples():
        stop = (
            "none"
            if pd.isna(r.sfs_stop_x0_m)
            else f"{mm(r.sfs_stop_x0_m)} mm, {1e9 * r.sfs_stop_time_s:.0f} ns"
        )
        out.append(
            f"| {100 * r.porosity:.1f} % | {r.seed} | {law_name(r)} | {r.impulse_pa_s:.0f} "
            f"| {mm(r.shielded_length_m)} | {r.n_collapsed} / {r.n_voids} | {r.mean_damage:.3f} "
            f"| {stop} | {mm(r.boundary_minus_sfs_stop_m)} | {percent(r.unaccounted_fraction)} "
            f"| {percent(r.momentum_unaccounted_fraction)} | {r.wall_s / 60:.0f} min |"
        )
    return out


def seed_means(t: pd.DataFrame) -> list[str]:
    out = ["", "| porosity | law | seeds | impulse (Pa s) | shielded (mm) | voids collapsed "
           "| mean damage | energy unaccounted |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    t = t.assign(shielded_mm=1e3 * t.shielded_length_m, name=[law_name(r) for r in t.itertuples()])
    for (por, name), g in t.groupby(["porosity_nominal", "name"], sort=False):
        if len(g) < 2:
            continue
        cells = [f"{g[c].mean():.3g} ± {g[c].std(ddof=1):.2g}" for c in STATS]
        lost = 100 * g.unaccounted_fraction
        cells.append(f"{lost.mean():.2f} ± {lost.std(ddof=1):.2f} %")
        seeds = ", ".join(str(s) for s in g.seed)
        out.append(f"| {100 * por:.1f} % | {name} | {seeds} | " + " | ".join(cells) + " |")
    return out


def main(path: str) -> None:
    t = pd.read_csv(path)
    if "break_shear_weight" not in t:
        sys.exit(f"{path}: no break_shear_weight column (reproduction_table.py writes it)")
    t["porosity_nominal"] = (100 * t.porosity).round(1) / 100  # 9.20 and 9.21 % alike
    order = {"seed": {93: -1}, "law": {"seed": 0, "rotational": 1}}  # seed 93 first, seed law first
    t = t.sort_values(
        ["porosity_nominal", "seed", "law", "break_shear_weight"],
        key=lambda c: c.map(order[c.name]).fillna(c) if c.name in order else c,
    )
    print("\n".join(rows_md(t) + seed_means(t)))


if __name__ == "__main__":
    main(sys.argv[1])

"""DIR/comparison/: a sweep's completed points side by side, and statistics over seeds.

- ``comparison.csv``: a row per completed point: ``index``, ``run_dir``, the swept keys,
  then the summary figures: those of ``lsmshock analyze``'s comparison
  (``analysis.compare.SUMMARY_COLUMNS``), then every other number of the run's
  analysis/summary.json (``waves.precursor_speed_m_s``, ``waves.hel_pa``, ...;
  bookkeeping such as frame counts and sample size left out). The table, comparison.png
  and collapse_ratio.png come from ``workflows.analyze.compare_runs``.
- ``aggregate.csv``: a row per combination of the swept keys other than the seed axis
  (``--seed-key``, ``seed`` by default): ``n`` (its points), ``<seed key>_values``, and
  for every figure ``<figure>_mean``, ``_std`` (n - 1; empty for one point), ``_min``,
  ``_max`` over the points that measured it. Without a seed axis every point is its own
  row (n = 1).
- ``aggregate.png``: the main figures against the first swept key that is not the seed
  axis, error bars the standard deviation over the seeds, a thin line the min-max range
  (``plots.sweep``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from lsmshock.analysis.compare import SUMMARY_COLUMNS, flatten
from lsmshock.sweep.manifest import Manifest
from lsmshock.sweep.spec import Sweep, label

#: summary.json numbers that describe the run, not its outcome
BOOKKEEPING = {"time_s", "n_frames", "sample_length_m", "width_m"}
STATS = ("mean", "std", "min", "max")


def figure_columns(summaries: list[dict]) -> list[str]:
    """SUMMARY_COLUMNS, then every other numeric leaf of the summaries, in their order."""
    cols = dict.fromkeys(SUMMARY_COLUMNS)
    for s in summaries:
        for k, v in flatten(s).items():
            numeric = isinstance(v, int | float) and not isinstance(v, bool)
            leaf = k.rsplit(".", 1)[-1]
            if (numeric or v is None) and k not in BOOKKEEPING and not leaf.endswith("_frames"):
                cols.setdefault(k)
    return [c for c in cols if any(c in flatten(s) for s in summaries)]


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    from lsmshock.io.outdir import atomic_path

    with atomic_path(path) as tmp:
        df.to_csv(tmp, index=False, float_format="%.9g")


def _cell(v):
    return v if isinstance(v, int | float | str) and not isinstance(v, bool) else label(v)


def summaries_of(
    sweep_dir: Path, sweep: Sweep, figures: bool, say: Callable[[str], None]
) -> list[tuple[int, Path, dict]]:
    """(index, run dir, summary) of every completed point: analysis/summary.json when it
    is up to date, else ``lsmshock analyze`` of the run now."""
    from lsmshock.workflows.analyze import analyze_run, summary_if_fresh

    out = []
    for row in Manifest(sweep_dir, sweep).rows():
        if row["status"] != "completed":
            continue
        path = sweep_dir / row["run_dir"]
        summary = summary_if_fresh(path)
        if summary is None:
            say(f"{path}: analysing")
            summary = analyze_run(path, figures=figures, say=say)
        out.append((int(row["index"]), path, summary))
    return out


def comparison(sweep: Sweep, done: list[tuple[int, Path, dict]], out: Path, figures: bool):
    """comparison.csv (and compare_runs' figures) in ``out``; the table."""
    from lsmshock.workflows.analyze import compare_runs

    base = compare_runs([(p, s) for _, p, s in done], out, figures=figures)
    cols = figure_columns([s for _, _, s in done])
    rows = []
    for (i, _, summary), (_, b) in zip(done, base.iterrows(), strict=True):
        point = sweep.points[i]
        flat = flatten(summary)
        row = {"index": i, "run_dir": point.run_dir}
        row.update({k: _cell(v) for k, v in point.values.items()})
        for c in cols:  # compare_runs' own columns from its table, the rest from the summary
            v = b[c] if c in base.columns else flat.get(c)
            row[c] = math.nan if v is None else v
        rows.append(row)
    table = pd.DataFrame(rows, columns=["index", "run_dir", *sweep.keys, *cols])
    _write_csv(table, out / "comparison.csv")
    return table


def aggregate(table: pd.DataFrame, keys: list[str], seed_key: str) -> pd.DataFrame:
    """The statistics over ``seed_key`` of every figure column (see the module)."""
    group = [k for k in keys if k != seed_key]
    figs = [c for c in table.columns if c not in ("index", "run_dir", *keys)]
    if seed_key not in keys:  # no seed axis: each point alone
        group = [*keys]
    grouped = table.groupby(group, sort=False, dropna=False) if group else [((), table)]
    rows = []
    for key, part in grouped:
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(group, key, strict=True))
        row["n"] = len(part)
        if seed_key in keys:
            row[f"{seed_key}_values"] = " ".join(str(v) for v in part[seed_key])
        for c in figs:
            v = pd.to_numeric(part[c], errors="coerce")
            row.update({f"{c}_{s}": getattr(v, s)() for s in STATS})
        rows.append(row)
    return pd.DataFrame(rows)


def write_comparison(
    sweep_dir: Path,
    sweep: Sweep,
    *,
    figures: bool = True,
    seed_key: str = "seed",
    say: Callable[[str], None] = lambda m: None,
) -> tuple[pd.DataFrame, pd.DataFrame] | None:
    """DIR/comparison/ (see the module) of the completed points; None when none has."""
    done = summaries_of(sweep_dir, sweep, figures, say)
    if not done:
        return None
    out = sweep_dir / "comparison"
    out.mkdir(exist_ok=True)
    table = comparison(sweep, done, out, figures)
    agg = aggregate(table, sweep.keys, seed_key)
    _write_csv(agg, out / "aggregate.csv")
    if figures:
        from lsmshock import plots
        from lsmshock.plots.sweep import aggregate_figure

        x = next((k for k in sweep.keys if k != seed_key), None)
        others = [k for k in sweep.keys if k not in (seed_key, x)]
        plots.save(aggregate_figure(agg, x, others, seed_key), out / "aggregate.png")
    return table, agg

"""Benchmark figures: the cost of a step against particles, steps and damage
(scripts/bench_scaling.py)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from lsmshock.plots.base import column, has_rows, note


def scaling_figure(table) -> Figure:
    """Three panels from bench_scaling's records (column ``part`` selects them):
    s per step against particles (log-log, with the line through the smallest size at
    slope 1, i.e. linear cost), wall time against steps (with the fitted line), and the
    cost per bond-update relative to the undamaged lattice against the fraction of bonds
    broken (random breaks in a creeping lattice, and checkpoints of real runs against
    their t = 0, broken fraction of the whole scene's bonds)."""
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14, 4.2), layout="constrained")
    parts = table["part"] if has_rows(table, "part") else None

    def rows(name):
        return table[parts == name] if parts is not None else None

    p = rows("particles")
    a1.set_title("cost against particle count", fontsize=10)
    a1.set_xlabel("particles")
    a1.set_ylabel("s per step")
    if has_rows(p, "n_particles", "s_per_step"):
        n, s = column(p, "n_particles"), column(p, "s_per_step")
        a1.loglog(n, s, "o-", label="measured")
        a1.loglog(n, s[0] * n / n[0], "--", color="0.5", label="linear from the smallest")
        a1.legend(fontsize=8)
    else:
        note(a1, "no data")
    a1.grid(alpha=0.3, which="both")

    st = rows("steps")
    a2.set_title("cost against steps", fontsize=10)
    a2.set_xlabel("steps in one advance")
    a2.set_ylabel("wall s")
    if has_rows(st, "steps", "wall_s", "fit_s_per_step", "fit_intercept_s"):
        steps, wall = column(st, "steps"), column(st, "wall_s")
        a, b = column(st, "fit_intercept_s")[0], column(st, "fit_s_per_step")[0]
        a2.plot(steps, wall, "o", label=f"measured ({int(column(st, 'n_particles')[0])} particles)")
        line = np.linspace(0, steps.max(), 50)
        fit = f"{a * 1e3:.1f} ms + {b * 1e3:.2f} ms x S"
        a2.plot(line, a + b * line, "--", color="0.5", label=fit)
        a2.legend(fontsize=8)
    else:
        note(a2, "no data")
    a2.grid(alpha=0.3)

    a3.set_title("cost against damage", fontsize=10)
    a3.set_xlabel("fraction of bonds broken")
    a3.set_ylabel("cost per bond-update / same scene undamaged")
    series = (
        (
            rows("damage"),
            "damaged_fraction",
            "relative_to_undamaged",
            "o-",
            "random breaks, creeping lattice",
        ),
        (
            rows("states"),
            "broken_fraction",
            "relative_to_fresh",
            "s",
            "run checkpoints (whole scene's bonds)",
        ),
    )
    drew = False
    for part, x, y, style, label in series:
        if has_rows(part, x, y):
            a3.plot(column(part, x), column(part, y), style, label=label)
            drew = True
    if drew:
        a3.axhline(1.0, color="0.5", lw=0.8)
        a3.legend(fontsize=8)
    else:
        note(a3, "no data")
    a3.grid(alpha=0.3)
    return fig

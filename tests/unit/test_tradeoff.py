"""lsmshock.tradeoff, the bookkeeping of scripts/studies/tradeoff.py: errors and costs against the
reference (the runs themselves are the script's job; here a synthetic table with known
answers)."""

from __future__ import annotations

import pandas as pd
import pytest

from lsmshock import tradeoff


def test_errors_are_relative_to_the_reference_and_lost_figures_are_named():
    base = {k: 1.0 for k in tradeoff.METRICS}
    rows = [
        {"variant": "reference", "wall_s": 100.0, **base},
        {"variant": "coarse", "wall_s": 10.0, **base, "hel_pa": 1.1, "mean_damage": 0.5},
        {"variant": "sparse", "wall_s": 50.0, **base, "precursor_speed_m_s": None},
    ]
    t = tradeoff.errors(pd.DataFrame(rows)).set_index("variant")
    assert t.loc["coarse", "cost_vs_reference"] == pytest.approx(0.1)
    assert t.loc["coarse", "err_hel_pa"] == pytest.approx(0.1)
    assert t.loc["coarse", "max_error"] == pytest.approx(0.5)  # the damage, halved
    assert t.loc["reference", "max_error"] == 0 and t.loc["reference", "lost_metrics"] == ""
    assert t.loc["sparse", "lost_metrics"] == "precursor_speed_m_s"


def test_every_variant_changes_one_knob():
    v = tradeoff.variants(1e-8)
    assert v["reference"] == []
    assert all(len({s.split(".")[0] for s in sets}) == 1 for k, sets in v.items() if sets)

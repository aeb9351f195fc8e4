"""One bond threshold is one material in tension under both spring laws, and the recorded
calibration is what the code gives (docs/rotational-law.md, "Calibration").

lsmshock/griffith.py: a centre-cracked dense strip (80 rows, W = 69.3 l; crack half-length 6 l)
pulled quasi-statically; the far stress at which the crack-tip bond first breaks, as the
energy release rate G / G_c it means. docs/results/griffith.json records the rows the
docs quote. Measured: seed 2.134, rotational (w = 1/4) 2.124, so U_s = G_c l t / 2 means
about 2.1 G_c at this crack length under either law, not the config's K_IC-derived G_c.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lsmshock.griffith import griffith_record

RECORDED = Path(__file__).parents[2] / "docs" / "results" / "griffith.json"


def recorded(law: str, weight: float, a_l: int) -> dict:
    for line in RECORDED.read_text().splitlines():
        row = json.loads(line)
        if row["law"] == law and row["crack_half_length_l"] == a_l:
            if law == "seed" or row["break_shear_weight"] == weight:
                return row
    raise LookupError((law, weight, a_l))


CASES = {"seed": ("seed", 0.25), "rotational": ("rotational", 0.25), "w1": ("rotational", 1.0)}


@pytest.fixture(scope="module")
def rows():
    return {name: griffith_record(*case, 6) for name, case in CASES.items()}


@pytest.mark.parametrize("name", list(CASES))
def test_the_recorded_griffith_rows_are_what_the_code_gives(rows, name):
    want = recorded(*CASES[name], 6)
    for key in ("sigma_c_pa", "g_j_m2", "g_over_gc"):
        assert rows[name][key] == pytest.approx(want[key], rel=1e-6), key


def test_one_threshold_gives_one_tensile_toughness_under_both_laws(rows):
    """The calibration's claim in tension (w = 1/4): the first tip break of the same
    cracked strip comes at the same G within 1 % under the two laws (measured 0.5 %)."""
    seed, rot = rows["seed"]["g_over_gc"], rows["rotational"]["g_over_gc"]
    assert rot == pytest.approx(seed, rel=1e-2)
    assert 1.5 < seed < 3.0  # neither law breaks the tip at the config's G_c

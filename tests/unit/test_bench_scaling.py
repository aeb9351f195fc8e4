"""lsmshock.scenes' damage knob (scripts/bench_scaling.py's) breaks bonds as the kernel does, and
the scaling records (the timings themselves are the script's job)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from lsmshock import plots
from lsmshock.sample import build_sample
from lsmshock.scenes import break_bonds, broken_fractions, dense_config
from lsmshock.solver import Simulation


@pytest.fixture(scope="module")
def dense_sim():
    cfg = dense_config(3e3)
    return build_sample(cfg)[0], cfg


def test_broken_bonds_clear_both_slots_and_meet_the_fraction(dense_sim):
    sample, cfg = dense_sim
    sim = Simulation(sample, cfg)
    before = sim.broken_counts()[0]
    broken = break_bonds(sim.state.intact, sim.net.neighbour, 0.1, seed=1)
    assert sim.broken_counts()[0] - before == broken
    assert broken == pytest.approx(0.1 * sim.net.n_bonds, rel=0.1)
    whole, own = broken_fractions(sim.state.intact, sim.net.neighbour, sample.region == 0)
    assert whole == pytest.approx((before + broken) / sim.net.n_bonds, rel=1e-12)
    assert own == pytest.approx(0.1, abs=0.02)  # random, so the sample's share alike
    nbr, bits = sim.net.neighbour, sim.state.intact
    for i, k in zip(*np.nonzero(nbr >= 0), strict=True):  # a bond is intact at both ends or none
        j = nbr[i, k]
        assert bool(bits[i] >> k & 1) == bool(bits[j] >> ((k + 3) % 6) & 1)
    sim.advance(5)
    assert len(sim.state.pairs.cand) > 0.3 * sim.net.n  # most particles now miss a bond: candidates


def test_scaling_figure_draws_all_three_parts_and_survives_missing_ones(tmp_path):
    rows = [{"part": "particles", "n_particles": n, "s_per_step": 1e-8 * n} for n in (1e4, 1e5)]
    rows += [
        {
            "part": "steps",
            "n_particles": 1e5,
            "steps": s,
            "wall_s": 0.01 + 1e-3 * s,
            "fit_s_per_step": 1e-3,
            "fit_intercept_s": 0.01,
        }
        for s in (50, 100)
    ]
    rows += [
        {
            "part": "damage",
            "n_particles": 1e5,
            "damaged_fraction": f,
            "s_per_step": 1e-3 + f,
            "relative_to_undamaged": 1 + f,
        }
        for f in (0, 0.1)
    ]
    assert plots.save(plots.scaling_figure(pd.DataFrame(rows)), tmp_path / "a.png").stat().st_size
    only = pd.DataFrame(rows[:2])
    assert plots.save(plots.scaling_figure(only), tmp_path / "b.png").stat().st_size

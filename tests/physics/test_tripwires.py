"""Tripwires on the seed law's known defects: each is bounded a little above its size
today, so that a change which makes one larger fails here instead of being recorded into
a golden. The strict xfails of tests/physics/test_extremes.py say that the defects exist
(NEWTON_AFTER_SURFACE_BREAKS, ENERGY_AFTER_SURFACE_BREAKS: breaking a bond of a void-rim,
one-triangle element leaves a net internal force and creates energy, docs/model.md §3a); these
say how large they may be. Under the rotational law (docs/model.md §3b) each bond's forces
cancel whatever breaks: its momentum is held to round-off.

Sizes measured 2026-12 on this repository (one thread; the figures do not depend on the
thread count, tests/cli/test_run.py), bounds about 10 % above them:

- one void (GEOMETRIES), 300 m/s piston, 300 steps: momentum − impulse = +6.2e-3 of the
  impulse (the xfail's reason, written earlier, says +0.54 %); rotational 1.6e-15;
- 40 % porosity, the same: +1.73e-2 (reason: 1.6 %); rotational 4e-16; energy
  unaccounted = -7.74e-2 of the input (reason: -7.6e-2); rotational +3.0e-5 (+4.85e-3
  and -7.85e-2 while the ledger booked the friction at the half step, before 2026-12-24);
- configs/small.toml to its end (50 ns, a 300 m/s flyer): p / p0 − 1 = +1.71e-2 at the
  end, +2.6e-2 at its largest (20 ns); rotational below 1e-14 on every row;
- one void, a 300 m/s 3 ns pulse into an absorbing end, 1500 steps (series.csv's
  ``unaccounted_momentum_x_kg_m_s``): 3.15e-2 of the drive's impulse; rotational
  1.7e-15 (by then the dashpot took out 1.08 times the drive's impulse: the released
  piston's momentum too).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import run_rows

from lsmshock.config import load_config
from lsmshock.io.sample_h5 import read_sample
from lsmshock.observables import Observed
from lsmshock.sample import build_sample
from lsmshock.sample.lattice import REGION_FLYER
from lsmshock.scenes import GEOMETRIES
from lsmshock.solver import Simulation

ROOT = Path(__file__).resolve().parents[2]
SMALL = ROOT / "configs" / "small.toml"

#: |momentum / impulse − 1| after 300 steps at 300 m/s
MOMENTUM_DRIFT = {
    ("one void", "seed"): 7e-3,  # measured 6.23e-3
    ("porosity 40 %", "seed"): 1.9e-2,  # measured 1.726e-2
    ("one void", "rotational"): 1e-12,  # round-off (measured 1.6e-15)
    ("porosity 40 %", "rotational"): 1e-12,  # round-off (measured 4e-16)
}
#: the 40 % porous run's unaccounted energy / input: (lowest, highest) allowed
ENERGY_AT_40PC = {
    "seed": (-8.6e-2, 0.02),  # measured -7.74e-2: energy created
    "rotational": (-1e-4, 1e-4),  # measured +2.96e-5: integration error
}
#: configs/small.toml: |p / p0 − 1| at the end and at its largest over the series rows
SMALL_DRIFT = {
    "seed": (1.9e-2, 2.9e-2),  # measured 1.71e-2 and 2.6e-2
    "rotational": (1e-12, 1e-12),  # round-off (measured below 1e-14)
}


#: small scenes: one Numba thread (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("one_numba_thread")


def say(capsys, msg: str) -> None:
    """Print a measured size (``-s`` not needed), to update the bounds with."""
    with capsys.disabled():
        print(f"\n  {msg}")


def fracturing(name: str, law: str) -> Simulation:
    """The geometry ``name`` under a 300 m/s piston after 300 steps (test_extremes.py's
    Newton and energy tests, with their defaults: dt 0.2 x the bound, friction 0.3)."""
    cfg = load_config(None, [*GEOMETRIES[name], "loading.velocity_m_s=300", f"model.law={law}"])
    sim = Simulation(build_sample(cfg)[0], cfg)
    sim.advance(300)
    return sim


@pytest.mark.parametrize(("name", "law"), list(MOMENTUM_DRIFT))
def test_the_momentum_drift_of_a_fracturing_run_is_bounded(name, law, capsys):
    sim = fracturing(name, law)
    assert sim.diagnostics()["broken_bonds"] > 500
    impulse = float(sim.state.accumulator("impulse_x_n_s"))
    drift = sim.momentum_x() / impulse - 1
    say(capsys, f"{name}, {law}: momentum / impulse - 1 = {drift:.3g}")
    assert abs(drift) < MOMENTUM_DRIFT[name, law], f"momentum / impulse - 1 = {drift:.4g}"


@pytest.mark.parametrize("law", list(ENERGY_AT_40PC))
def test_the_energy_created_at_40pc_porosity_is_bounded(law, capsys):
    sim = fracturing("porosity 40 %", law)
    d = sim.diagnostics()
    assert d["broken_bonds"] > 500
    error = d["unaccounted_energy_j"] / (d["work_done_j"] + d["initial_kinetic_energy_j"])
    say(capsys, f"porosity 40 %, {law}: unaccounted / input = {error:.3g}")
    low, high = ENERGY_AT_40PC[law]
    assert low < error < high, f"unaccounted / input = {error:.4g}"


def flyer_momentum(out: Path) -> float:
    """The flyer's momentum at impact from the sample alone: flyer particles x m x v_f,
    m = ρ (√3/2) l² t (one particle's share of the triangular lattice)."""
    cfg = load_config(out / "config.toml")
    s = read_sample(out / "sample.h5")
    m = cfg.material.density_kg_m3 * np.sqrt(3) / 2 * s.spacing_m**2 * s.thickness_m
    return float(np.sum(s.region == REGION_FLYER)) * m * cfg.loading.velocity_m_s


@pytest.mark.slow
@pytest.mark.parametrize("law", list(SMALL_DRIFT))
def test_small_toml_keeps_the_flyers_momentum_to_its_end(tmp_path, law, capsys):
    """configs/small.toml as shipped, to its end (50 ns; 13 s seed, 24 s rotational on
    one thread): a flyer and a free end, so the x momentum is the flyer's p0 on every
    row but for the seed law's drift."""
    cfg = load_config(SMALL, [f"model.law={law}"])
    out = tmp_path / "run"
    result, rows = run_rows(cfg, out)
    assert result.status == "completed"
    p0 = flyer_momentum(out)
    assert rows[0]["momentum_x_kg_m_s"] == pytest.approx(p0, rel=1e-12)
    assert rows[-1]["time_s"] == pytest.approx(cfg.run.duration_s, rel=1e-2)
    assert rows[-1]["broken_bonds"] > 10_000
    drift = np.array([r["momentum_x_kg_m_s"] / p0 - 1 for r in rows])
    k = int(np.abs(drift).argmax())
    say(capsys, f"small.toml, {law}: p / p0 - 1 = {drift[-1]:.3g} at the end, {drift[k]:.3g} "
                f"at {rows[k]['time_s'] * 1e9:.0f} ns")  # fmt: skip
    at_end, largest = SMALL_DRIFT[law]
    assert abs(drift[-1]) < at_end, f"p / p0 - 1 = {drift[-1]:.4g} at the end"
    assert np.abs(drift).max() < largest, f"|p / p0 - 1| up to {np.abs(drift).max():.4g}"


#: |unaccounted momentum| / the drive's impulse at the end of a released pulse whose wave
#: the dashpot has taken in (the series column ``unaccounted_momentum_x_kg_m_s``)
BALANCE = {
    "seed": (1e-3, 3.5e-2),  # measured 3.15e-2: the seed law creates it
    "rotational": (0.0, 1e-12),  # round-off
}


@pytest.mark.parametrize("law", list(BALANCE))
def test_the_momentum_balance_closes_through_release_and_dashpot(law, capsys):
    """One void under a 300 m/s, 3 ns pulse, an absorbing right end, 1500 steps (the
    release, and the wave into the dashpot, come well before the end): x momentum −
    initial − the drive's impulse (with the released piston's momentum) − the dashpot's
    is round-off under the rotational law, and the seed law's created momentum
    otherwise; the dashpot's impulse is not zero (the balance needs it)."""
    sets = [*GEOMETRIES["one void"], "loading.velocity_m_s=300", f"model.law={law}"]
    sets += ["loading.pulse_duration_s=3e-9", "loading.right_boundary='absorbing'"]
    cfg = load_config(None, sets)
    sim = Simulation(build_sample(cfg)[0], cfg)
    assert sim.drive.release_step is not None and sim.drive.release_step < 1500
    sim.advance(1500)
    assert not sim.drive.held and sim.diagnostics()["broken_bonds"] > 100
    o = Observed(sim)
    impulse = sim.state.accumulator("impulse_x_n_s")
    dashpot = sim.state.accumulator("dashpot_impulse_x_n_s")
    assert dashpot < -0.01 * impulse  # the dashpot took momentum out
    error = abs(o.unaccounted_momentum_x()) / impulse
    say(
        capsys,
        f"{law}: |unaccounted momentum| / impulse = {error:.3g} (dashpot {dashpot / impulse:.3g})",
    )
    low, high = BALANCE[law]
    assert low <= error < high, f"|unaccounted| / impulse = {error:.4g}"

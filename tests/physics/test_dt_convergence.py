"""The damage of a shattering sample converges in Δt once the friction law is fixed.

Contact friction is capped at c |v_t| below the Coulomb limit, c = m / (12 T), for the
explicit scheme's stability (kernels/contact.py). With T = Δt, as lsmshock first had it,
the law itself changed with the step: a finer step gave stronger friction at low slip,
and a void collapsing under the 300 m/s flyer broke 19 % fewer bonds by 200 ns at 0.2 x
the bound than at 0.9 x (155 298 against 191 588; ``scripts/studies/friction_cap_series.sh``).
With T a fixed fraction of the network's bound (``contact.friction_cap_time``), the step
only integrates the one law: the 0.4 x 0.2 mm polycrystal with one 50 µm void broke
191 690 bonds by 200 ns at Δt = 0.1 x the bound and 191 588 at 0.9 x (T = 0.9 x), where
T = Δt = 0.1 x gives 144 665. Without friction the steps agree too (446 981 at 0.2 x,
456 971 at 0.9 x: 2 %).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from lsmshock.config import load_config
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation, TimeStepTooLarge

SMALL = Path(__file__).resolve().parents[2] / "configs" / "small.toml"


def broken_bonds(dt_safety: float, cap_time: float) -> int:
    """Broken bonds of ``configs/small.toml`` (9.3 % porous polycrystal, 300 m/s flyer)
    after its 50 ns."""
    cfg = load_config(
        SMALL,
        [f"run.dt_safety={dt_safety}", f"contact.friction_cap_time={cap_time}"],
    )
    sim = Simulation(build_sample(cfg)[0], cfg)
    sim.advance(round(cfg.run.duration_s / sim.dt_s))
    return sim.diagnostics()["broken_bonds"]


@pytest.mark.slow
def test_shattering_damage_is_the_same_at_two_steps_under_one_friction_law():
    """Physics: at T = 0.9 x the bound, Δt = 0.9 and 0.3 x break the same bonds within
    2 % (measured 24 210 / 24 081; 0.1 x: 24 277). The cap is a model parameter, not a
    numerical one: T = 0.3 x (the old law at Δt = 0.3 x) breaks 13 % fewer (21 027),
    asserted more than 5 % fewer, so a cap that followed Δt again fails the first check."""
    coarse, fine = broken_bonds(0.9, 0.9), broken_bonds(0.3, 0.9)
    assert coarse > 10_000  # the sample shatters
    assert abs(fine - coarse) < 0.02 * coarse
    stiffer = broken_bonds(0.3, 0.3)
    assert stiffer < 0.95 * fine


def test_a_step_longer_than_the_friction_cap_time_is_refused_naming_both_keys():
    cfg = load_config(SMALL, ["run.dt_safety=0.95", "contact.friction_cap_time=0.9"])
    with pytest.raises(TimeStepTooLarge) as err:
        Simulation(build_sample(cfg)[0], cfg)
    msg = str(err.value)
    assert "contact.friction_cap_time = 0.9" in msg and "run.dt_safety <= 0.9" in msg
    ok = load_config(SMALL, ["run.dt_safety=0.9"])
    sim = Simulation(build_sample(ok)[0], ok)
    assert sim.dt_s == pytest.approx(0.9 * sim.dt_bound_s)
    # without friction there is no cap to outrun: the same step is accepted
    frictionless = ["run.dt_safety=0.95", "contact.friction_cap_time=0.9", "contact.friction=0"]
    free = load_config(SMALL, frictionless)
    sim = Simulation(build_sample(free)[0], free)
    assert sim.dt_s == pytest.approx(0.95 * sim.dt_bound_s)

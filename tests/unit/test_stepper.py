"""The time step of a Simulation and of its Stepper is fixed at construction: what was
derived from it (the release step of a pulse, the pair-list skin time, the flush-to-zero
floor) cannot fall out of step with an assigned one."""

from __future__ import annotations

import pytest
from conftest import small_config

from lsmshock.sample import build_sample
from lsmshock.solver import Simulation


@pytest.fixture(scope="module")
def sim():
    cfg = small_config(
        "lattice.length_m=36e-6",
        "lattice.width_m=16e-6",
        "voids.diameter_m=3e-6",
        "voids.tolerance=0.01",
        "grains.size_m=5e-6",
    )
    return Simulation(build_sample(cfg)[0], cfg)


def test_the_time_step_is_the_steppers(sim):
    assert sim.dt_s == sim.stepper.dt_s == sim.stepper.control.dt
    assert sim.dt_s < sim.dt_bound_s


def test_a_forced_time_step_is_a_new_simulation(sim):
    half = Simulation(sim.sample, sim.cfg, dt_s=0.5 * sim.dt_s)
    assert half.dt_s == half.stepper.control.dt == 0.5 * sim.dt_s
    assert half.stepper.pair_policy.skin_time_s == 0.5 * sim.stepper.pair_policy.skin_time_s


@pytest.mark.parametrize(
    ("owner", "hint"),
    [
        (lambda s: s, r"Simulation\(sample, cfg, dt_s=\.\.\.\)"),
        (lambda s: s.stepper, r"Stepper\(net, loading, cfg, dt_s=\.\.\.\)"),
    ],
    ids=["Simulation", "Stepper"],
)
def test_assigning_the_time_step_is_refused(sim, owner, hint):
    obj = owner(sim)
    before = obj.dt_s
    with pytest.raises(AttributeError, match=hint):
        obj.dt_s = 2 * before
    assert obj.dt_s == before == sim.stepper.control.dt

"""kernels/integrate.py ``run_steps`` against its plain-NumPy twin (tests/reference.py
``run_steps_ref``) on ~100 particles: the same trajectory, broken bonds and ledger."""

from __future__ import annotations

import numpy as np
import pytest
from reference import run_steps_ref

from lsmshock.config import load_config
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation

TINY = ["lattice.length_m=8e-6", "lattice.width_m=6.93e-6", "grains.enabled=false"]
SCENES = {
    # bonds, the held piston and the dashpot; nothing breaks, nothing touches
    "piston, dashpot": [
        "loading.kind=piston",
        "loading.velocity_m_s=50",
        'loading.right_boundary="absorbing"',
    ],
    # contact at the flyer's face, bonds breaking, the slot contacts, friction
    "flyer, fracture, contact": [
        "loading.kind=flyer",
        "loading.flyer_thickness_m=3e-6",
        "loading.velocity_m_s=1500",
        "fracture.grain_energy_j_m2=0.5",
        "fracture.gb_energy_j_m2=0.5",
        "contact.friction=0.3",
    ],
    # a pressure plate kicks its own velocity
    "pressure plate": ["loading.kind=pressure", "loading.pressure_pa=2e9"],
}
STEPS = 80


@pytest.mark.parametrize("scene", list(SCENES))
def test_run_steps_follow_the_plain_numpy_twin(scene):
    cfg = load_config(None, [*TINY, *SCENES[scene]])
    sim = Simulation(build_sample(cfg)[0], cfg)
    assert 60 < sim.net.n < 150
    s0, d = sim.state.copy(), sim.drive
    drive = {
        "driven": d.driven,
        "velocity": d.velocity.copy(),
        "push": d.push_n,
        "inv_mass": d.inv_mass,
        "dashpot": sim.loading.dashpot,
        "dashpot_c": sim.loading.dashpot_c,
    }
    u, v, _, intact, ledger = run_steps_ref(
        STEPS, sim.dt_s, sim.net, sim.stepper.law, s0.u, s0.v, s0.f, s0.intact, drive
    )
    sim.advance(STEPS)
    st = sim.state
    assert np.array_equal(st.intact, intact)
    for got, want in ((st.u, u), (st.v, v)):
        assert np.allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())
    for name, want in ledger.items():
        scale = max(abs(want), 1e-9 * abs(ledger["work_j"]) + 1e-300)
        assert st.accumulator(name) == pytest.approx(want, rel=1e-9, abs=1e-9 * scale), name
    if scene.startswith("flyer"):  # the case exercised what it says
        assert (st.intact != sim.net.intact0).any() and ledger["friction_j"] > 0
    if scene.startswith("piston"):
        assert ledger["dashpot_j"] > 0 and (st.intact == sim.net.intact0).all()

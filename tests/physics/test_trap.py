"""A short momentum trap that ends in the absorbing dashpot acts as a long trap.

A trap (docs/model.md §6) takes over the pulse's momentum through a contact interface, which
carries no tension, so the sample is left at rest. It works as long as nothing comes back
from its far end: a free end reflects the pulse as tension, and once that tension reaches
the interface the trap flies off and the rest of the pulse reflects into the sample as
tension. A dashpot of impedance ρ c_L (ρ c_T along y) per area on the trap's last column
absorbs a plane wave at normal incidence, so a short trap ending in it is, for a plane
pulse, a trap too long for its reflection to come back. The shipped ``pzt_*`` configs
rely on this: their 0.1 mm trap with the dashpot stands for the 2.1 mm the source's
800 ns would need.
"""

from __future__ import annotations

import numpy as np
import pytest

from lsmshock.config import load_config
from lsmshock.loading import wave_speeds
from lsmshock.sample import build_sample
from lsmshock.sample.lattice import REGION_SAMPLE, REGION_TRAP
from lsmshock.solver import Simulation

SAMPLE_M = 60e-6
FLYER_M = 20e-6  # the pulse is 2 x 20 um long in the sample
V_F = 100.0  # m/s: ~1.8 GPa, no bond breaks in compression (tension from a free end does)
DURATION_S = 40e-9  # the pulse has left the sample; the long trap's echo has not come back


def run(trap_m: float, end: str) -> tuple[np.ndarray, np.ndarray, float, int, int]:
    """Sample momentum (kg m/s) and the sample's mean |v_x| behind its rear face every
    ns, the trap's momentum at the end, and the particles of the sample and of the trap
    that lost a bond."""
    cfg = load_config(
        None,
        [
            f"lattice.length_m={SAMPLE_M}",
            "lattice.width_m=5.2e-6",
            "grains.enabled=false",
            "voids.porosity=0.0",
            "loading.kind=flyer",
            f"loading.flyer_thickness_m={FLYER_M}",
            f"loading.velocity_m_s={V_F}",
            f"loading.trap_length_m={trap_m}",
            f'loading.right_boundary="{end}"',
        ],
    )
    sim = Simulation(build_sample(cfg)[0], cfg)
    sample = sim.sample.region == REGION_SAMPLE
    trap = sim.sample.region == REGION_TRAP
    per_ns = round(1e-9 / sim.dt_s)
    momentum, speed = [], []
    while sim.time_s < DURATION_S:
        sim.advance(per_ns)
        momentum.append(sim.net.mass_kg * sim.state.v[sample, 0].sum())
        speed.append(np.abs(sim.state.v[sample, 0]).mean())
    lost = (sim.net.intact0 & ~sim.state.intact) > 0
    return (
        np.array(momentum),
        np.array(speed),
        sim.net.mass_kg * sim.state.v[trap, 0].sum(),
        int(np.count_nonzero(lost[sample])),
        int(np.count_nonzero(lost[trap])),
    )


@pytest.fixture(scope="module")
def long_trap():
    cfg = load_config(None, ["grains.enabled=false"])
    c_l, _ = wave_speeds(cfg)
    trap = 200e-6
    # its far end's echo reaches the interface after the run
    assert (SAMPLE_M + 2 * trap) / c_l > DURATION_S
    return run(trap, "free")


def test_a_short_trap_with_the_dashpot_leaves_the_sample_as_a_long_trap_does(long_trap):
    p_long, s_long, trap_p, broken_long, _ = long_trap
    p, s, _, broken_sample, broken_trap = run(10e-6, "absorbing")
    # the pulse breaks no bond; the long trap's free end spalls it as the run ends (60
    # bonds from 39.8 ns), in the trap, after the pulse has left the sample
    assert broken_sample == broken_trap == 0 and broken_long == 0
    peak = np.abs(p_long).max()
    assert trap_p > 0.5 * peak  # the long trap took the pulse over
    assert np.abs(p - p_long).max() < 0.02 * peak
    # at the end the sample is at rest in both (the pulse has left it)
    assert s_long[-1] < 0.05 * V_F
    assert s[-1] == pytest.approx(s_long[-1], abs=0.01 * V_F)


def test_a_short_free_trap_flies_off_and_leaves_the_pulse_in_the_sample(long_trap):
    """The control: the same short trap with a free end lets part of the pulse reflect
    into the sample, so the comparison above can fail."""
    p_long, s_long, _, _, _ = long_trap
    _, s, _, broken_sample, _ = run(10e-6, "free")
    assert s[-1] > s_long[-1] + 0.1 * V_F
    assert broken_sample > 0  # the pulse reflected as tension spalls the sample (13 ns)

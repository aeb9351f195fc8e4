"""A square pulse: the piston driven at v_p for τ, then released (``loading.pulse_duration_s``).

In a linear-elastic strip the piston launches σxx = ρ c_L v_p (docs/model.md §6); once it goes
free the face unloads, so the sample carries a pulse c_L τ long with the unloaded state
behind it. A flyer of the same material at v_f = 2 v_p, d_f = c_L τ / 2 thick, gives the
same pulse (u_p = v_f / 2 by symmetry, the flyer's rear release reaches the face after
2 d_f / c_L): the square pulse is that flyer's pulse, with no flyer left behind to push
again. Released, the piston keeps v_p: its kinetic energy joins the work put in, so the
energy balance does not jump, and the sample's momentum stays what the drive gave it.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import through_checkpoint

from lsmshock.config import ConfigError, load_config
from lsmshock.loading import wave_speeds
from lsmshock.sample import build_sample
from lsmshock.sample.lattice import REGION_SAMPLE
from lsmshock.solver import Simulation

V_P = 50.0  # m/s: 1.8 GPa, no bond breaks
TAU_S = 10e-9  # a pulse 72 um long
T_END_S = 30e-9  # the pulse has fully entered and runs 0.14-0.22 mm in


def _cfg(extra: list[str]):
    return load_config(
        None,
        [
            "lattice.length_m=300e-6",
            "lattice.width_m=5.2e-6",
            "grains.enabled=false",
            "voids.porosity=0.0",
            *extra,
        ],
    )


def _piston(tau_s: float) -> Simulation:
    cfg = _cfg([f"loading.velocity_m_s={V_P}", f"loading.pulse_duration_s={tau_s}"])
    return Simulation(build_sample(cfg)[0], cfg)


def _compression(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """(bin centres from the impact face, compressive stress −σxx averaged over the
    particles whose initial x lies in the bin), 2 um bins over the sample (a dense strip:
    every bin holds the same particles)."""
    keep = sim.sample.region == REGION_SAMPLE
    x0 = sim.sample.position_m[keep, 0]
    x0 = x0 - x0.min()
    b = (x0 // 2e-6).astype(np.int64)
    n = np.bincount(b)
    s = -np.bincount(b, sim.stress()[keep, 0]) / np.maximum(n, 1)
    return (np.arange(len(n)) + 0.5) * 2e-6, s


@pytest.fixture(scope="module")
def pulse():
    sim = _piston(TAU_S)
    rows = []
    while sim.time_s < T_END_S:
        sim.advance(round(1e-9 / sim.dt_s))
        rows.append(sim.diagnostics())
    return sim, rows


def test_the_released_piston_leaves_a_square_pulse_c_l_tau_long(pulse):
    sim, _ = pulse
    cfg = sim.cfg
    c_l, _ = wave_speeds(cfg)
    plateau = cfg.material.density_kg_m3 * c_l * V_P
    x, s = _compression(sim)
    front = c_l * sim.time_s
    tail = c_l * (sim.time_s - TAU_S)
    inside = (x > tail + 10e-6) & (x < front - 10e-6)
    assert np.median(s[inside]) == pytest.approx(plateau, rel=0.03)
    above = x[s > 0.5 * plateau]
    assert above.max() - above.min() == pytest.approx(c_l * TAU_S, abs=8e-6)
    behind = x < tail - 10e-6
    assert np.abs(s[behind]).max() < 0.05 * plateau


def test_a_sustained_piston_keeps_the_face_loaded():
    """The control: without the release the region behind the pulse stays at the plateau,
    so the assertion on the unloaded state above can fail."""
    sim = _piston(0.0)
    sim.advance(round(T_END_S / sim.dt_s))
    assert sim.broken_counts()[0] == 0  # V_P: no bond breaks
    c_l, _ = wave_speeds(sim.cfg)
    plateau = sim.cfg.material.density_kg_m3 * c_l * V_P
    x, s = _compression(sim)
    behind = x < c_l * (sim.time_s - TAU_S) - 10e-6
    assert np.median(s[behind]) > 0.9 * plateau


def test_the_square_pulse_is_a_same_material_flyer_pulse(pulse):
    sim, _ = pulse
    c_l, _ = wave_speeds(sim.cfg)
    d_f = c_l * TAU_S / 2
    cfg = _cfg(
        [
            "loading.kind=flyer",
            f"loading.flyer_thickness_m={d_f}",
            f"loading.velocity_m_s={2 * V_P}",
        ]
    )
    flyer = Simulation(build_sample(cfg)[0], cfg)
    flyer.advance(round(sim.time_s / flyer.dt_s))
    assert flyer.broken_counts()[0] == 0  # 2 V_P on a flyer of the same material: u_p = V_P
    plateau = cfg.material.density_kg_m3 * c_l * V_P
    x, s_pulse = _compression(sim)
    _, s_flyer = _compression(flyer)
    # the same pulse: the same impulse per area and the same position, within the ringing
    assert np.trapezoid(s_flyer, x) == pytest.approx(np.trapezoid(s_pulse, x), rel=0.03)
    centre = np.trapezoid(x * s_pulse, x) / np.trapezoid(s_pulse, x)
    centre_f = np.trapezoid(x * s_flyer, x) / np.trapezoid(s_flyer, x)
    assert centre_f == pytest.approx(centre, abs=3e-6)
    assert np.abs(s_flyer - s_pulse).max() < 0.35 * plateau  # the fronts ring alike


def test_the_release_keeps_the_energy_balance_and_the_momentum(pulse):
    sim, rows = pulse
    assert all(r["broken_bonds"] == 0 for r in rows)  # V_P: no bond breaks
    put_in = rows[-1]["work_done_j"] + rows[-1]["initial_kinetic_energy_j"]
    for r in rows:
        assert abs(r["unaccounted_energy_j"]) < 2e-3 * put_in
    p = np.array([r["momentum_x_kg_m_s"] for r in rows])
    t = np.array([r["time_s"] for r in rows])
    after = p[t > TAU_S + 1e-9]
    assert np.abs(after - after[0]).max() < 1e-3 * abs(after[0])
    # what the drive gave: the impulse of σ = ρ c_L v_p over τ on the face, per width
    c_l, _ = wave_speeds(sim.cfg)
    area = sim.sample.width_m * sim.sample.thickness_m
    impulse = sim.cfg.material.density_kg_m3 * c_l * V_P * TAU_S * area
    assert after[0] == pytest.approx(impulse, rel=0.05)


def test_a_run_resumed_across_the_release_follows_the_uninterrupted_one(tmp_path):
    """A checkpoint taken before or after the release resumes onto the same trajectory as
    the run that went on (the piston goes free at the same step, and its kinetic energy
    is counted in the work once)."""
    steps = round(TAU_S / _piston(TAU_S).dt_s)
    for before in (steps - 30, steps + 20):
        first = _piston(TAU_S)
        first.advance(before)
        saved = through_checkpoint(first, tmp_path / "checkpoint.npz")
        again = _piston(TAU_S)
        again.restore(saved)
        assert len(again.drive.driven) == (len(first.drive.driven))
        first.advance(50, keep_pairs=True)
        again.advance(50, keep_pairs=True)
        assert len(again.drive.driven) == 0
        assert again.state_sha256() == first.state_sha256()
        assert again.state.acc["work_j"][0] == first.state.acc["work_j"][0]


def test_a_pulse_duration_needs_a_piston():
    with pytest.raises(ConfigError, match="loading.pulse_duration_s"):
        _cfg(["loading.kind=flyer", "loading.pulse_duration_s=1e-8"])
    with pytest.raises(ConfigError, match="loading.pulse_duration_s"):
        _cfg(["loading.pulse_duration_s=-1e-9"])

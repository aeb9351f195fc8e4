"""A pressure on the face (``loading.kind = "pressure"``): the piston columns move as one
plate along x, pushed by the stress p, M dV/dt = p W t + F_x (lsmshock/loading.py).

In a linear-elastic strip the plate settles at u_p = p / (ρ c_L) and launches σxx = p,
the state a velocity piston at that u_p launches (docs/model.md §6). What differs is the
impulse: the plate gives p W t τ whatever the face does, where a velocity piston gives
what the face resists with, much less when the face gives way (a void behind it).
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

U_P = 50.0  # m/s: 1.8 GPa, no bond breaks
TAU_S = 10e-9  # a pulse 72 um long
T_END_S = 30e-9
STRIP = ["lattice.length_m=300e-6", "lattice.width_m=5.2e-6"]
# a 50 um void whose rim is 3 um behind the face of a 60 um wide strip
FACE_VOID = [
    "lattice.length_m=300e-6",
    "lattice.width_m=60e-6",
    "voids.explicit=[{x_m=28e-6, y_m=30e-6, diameter_m=50e-6}]",
]


def _pressure_pa() -> float:
    cfg = load_config(None, [])
    c_l, _ = wave_speeds(cfg)
    return cfg.material.density_kg_m3 * c_l * U_P


def _sim(scene: list[str], loading: list[str]) -> Simulation:
    base = ["grains.enabled=false", "voids.porosity=0.0"]
    cfg = load_config(None, [*base, *scene, *loading])
    return Simulation(build_sample(cfg)[0], cfg)


def _pressure(scene: list[str], p: float, tau_s: float = TAU_S) -> Simulation:
    return _sim(scene, ["loading.kind=pressure", f"loading.pressure_pa={p}",
                        f"loading.pulse_duration_s={tau_s}"])  # fmt: skip


def _piston(scene: list[str], v: float, tau_s: float = TAU_S) -> Simulation:
    return _sim(scene, [f"loading.velocity_m_s={v}", f"loading.pulse_duration_s={tau_s}"])


def _total_momentum(sim: Simulation) -> float:
    """Σ m v_x over every particle, the plate's included (kg m/s)."""
    return sim.net.mass_kg * float(np.sum(sim.state.v[:, 0]))


def _compression(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """(2 um bins of initial x from the face, −σxx averaged in each) over the sample."""
    keep = sim.sample.region == REGION_SAMPLE
    x0 = sim.sample.position_m[keep, 0]
    b = ((x0 - x0.min()) // 2e-6).astype(np.int64)
    n = np.bincount(b)
    return (np.arange(len(n)) + 0.5) * 2e-6, -np.bincount(b, sim.stress()[keep, 0]) / n


@pytest.fixture(scope="module")
def strip():
    """The elastic strip under the pulse: (simulation, rows, plate velocity per row)."""
    sim = _pressure(STRIP, _pressure_pa())
    rows, plate = [], []
    while sim.time_s < T_END_S:
        sim.advance(round(1e-9 / sim.dt_s))
        rows.append(sim.diagnostics() | {"total_momentum": _total_momentum(sim)})
        plate.append(float(sim.drive.velocity[0]) if sim.drive.held else np.nan)
    return sim, rows, np.array(plate)


def test_the_plate_settles_at_p_over_rho_c_l_and_launches_sigma_p(strip):
    sim, rows, plate = strip
    t = np.array([r["time_s"] for r in rows])
    driven = (t > 3e-9) & (t < TAU_S)  # after the plate's first ring
    assert np.abs(plate[driven] / U_P - 1).max() < 0.01
    p = _pressure_pa()
    c_l, _ = wave_speeds(sim.cfg)
    x, s = _compression(sim)
    front, tail = c_l * sim.time_s, c_l * (sim.time_s - TAU_S)
    inside = (x > tail + 10e-6) & (x < front - 10e-6)
    assert np.median(s[inside]) == pytest.approx(p, rel=0.03)
    above = x[s > 0.5 * p]
    assert above.max() - above.min() == pytest.approx(c_l * TAU_S, abs=8e-6)
    # unloaded behind, but for the lattice's trailing ringing: its largest 2 um bin reads
    # 5.14 % of p in the element stress (observables.stress), 4.94 % in the bond virial
    # used before 2026-12-22 (the same field; rms 1.49 % and 1.40 %); its mean is ~0
    behind = s[x < tail - 10e-6]
    assert np.abs(behind).max() < 0.06 * p
    assert abs(behind.mean()) < 0.01 * p


def test_it_is_the_velocity_pistons_pulse_in_an_elastic_strip(strip):
    """A velocity piston at u_p = p / (ρ c_L) gives the elastic strip the same impulse
    p W t τ (measured: 0.995 of it) and the same pulse, within the fronts' ringing."""
    sim, _, _ = strip
    piston = _piston(STRIP, U_P)
    piston.advance(sim.step)
    assert piston.broken_counts()[0] == 0  # U_P: no bond breaks
    p = _pressure_pa()
    area = sim.sample.width_m * sim.sample.thickness_m
    assert piston.state.accumulator("impulse_x_n_s") / area == pytest.approx(p * TAU_S, rel=0.01)
    _, s = _compression(sim)
    _, s_piston = _compression(piston)
    assert np.abs(s - s_piston).max() < 0.35 * p


def test_the_momentum_is_the_applied_impulse_and_the_energy_balances(strip):
    """Σ m v = p W t min(t, τ) to rounding (internal forces cancel, the kicks give the
    push exactly), and the energy balance holds through the release."""
    sim, rows, _ = strip
    assert all(r["broken_bonds"] == 0 for r in rows)  # U_P: no bond breaks
    push = _pressure_pa() * sim.sample.width_m * sim.sample.thickness_m
    for r in rows:
        pushed_s = min(r["step"], sim.drive.release_step) * sim.dt_s
        assert r["total_momentum"] == pytest.approx(push * pushed_s, rel=1e-9)
        put_in = r["work_done_j"] + r["initial_kinetic_energy_j"]
        assert abs(r["unaccounted_energy_j"]) < 2e-3 * put_in


def test_the_impulse_does_not_depend_on_the_face():
    """A void 3 um behind the face: the plate still gives p W t τ (to the 1 % that the
    seed springs' fracture lets momentum drift, docs/model.md §3a), while a velocity piston
    at the same u_p gives what the thin, breaking ligament resists with (the control:
    under half)."""
    p, tau = 3 * _pressure_pa(), 20e-9  # 5.4 GPa: the face shatters
    pressure = _pressure(FACE_VOID, p, tau)
    piston = _piston(FACE_VOID, 3 * U_P, tau)
    impulse = p * pressure.sample.width_m * pressure.sample.thickness_m * tau
    for sim in (pressure, piston):
        sim.advance(round(1.5 * tau / sim.dt_s))
    assert pressure.diagnostics()["broken_bonds"] > 1000
    assert _total_momentum(pressure) == pytest.approx(impulse, rel=0.01)
    assert _total_momentum(piston) < 0.5 * impulse


def test_a_run_resumed_during_or_after_the_pulse_follows_the_uninterrupted_one(tmp_path):
    """The plate's velocity lives in the state (its particles'), so a checkpoint during
    the pulse resumes onto the same trajectory, as one after the release does."""
    p = _pressure_pa()
    steps = _pressure(STRIP, p).drive.release_step
    for before in (steps // 2, steps + 20):
        first = _pressure(STRIP, p)
        first.advance(before)
        saved = through_checkpoint(first, tmp_path / "checkpoint.npz")
        again = _pressure(STRIP, p)
        again.restore(saved)
        first.advance(60, keep_pairs=True)
        again.advance(60, keep_pairs=True)
        assert again.state_sha256() == first.state_sha256()
        assert again.state.acc["work_j"][0] == first.state.acc["work_j"][0]


@pytest.mark.parametrize(
    ("sets", "key"),
    [
        (["loading.kind=pressure"], "loading.pressure_pa"),
        (["loading.pressure_pa=1e9"], "loading.pressure_pa"),
        (["loading.kind=flyer", "loading.pressure_pa=1e9"], "loading.pressure_pa"),
        (
            ["loading.kind=pressure", "loading.pressure_pa=1e9", "loading.piston_direction=y"],
            "loading.piston_direction",
        ),
        (["loading.kind=pressure", "loading.pressure_pa=-1"], "loading.pressure_pa"),
    ],
)
def test_a_pressure_config_error_names_its_key(sets, key):
    with pytest.raises(ConfigError, match=key):
        load_config(None, sets)

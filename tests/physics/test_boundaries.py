"""The absorbing right end (loading.right_boundary = "absorbing", docs/model.md §6) and the
shipped "production" setting (configs/presets/production.toml: the 0.1 mm trap ahead of
the dashpot, dt 0.9 x the bound).

The dashpot on the last column, c = ρ c h t per particle (c_L along x, c_T along y),
is the impedance of the continuum: a plane wave at normal incidence leaves through it.
On the lattice the pulse's dispersive tail (the square pulse's short waves, slower and
not matched) drains over several crossings, so the energy left falls below 1e-3 of the
input only after ~70 ns here; a free end, the control, keeps it all.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import run_rows

from lsmshock.config import load_config
from lsmshock.loading import wave_speeds
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation

ROOT = Path(__file__).resolve().parents[2]
#: a dense 60 um strip under a 5 ns square pulse (a 36 um longitudinal, 23 um transverse
#: pulse), far below any break
STRIP = [
    "lattice.length_m=60e-6",
    "lattice.width_m=5.2e-6",
    "grains.enabled=false",
    "voids.porosity=0",
    "loading.pulse_duration_s=5e-9",
]
PULSES = {"longitudinal": ("x", 50.0), "transverse": ("y", 20.0)}
#: |unaccounted / input| at the end of the production strip: measured -4.63e-6
#: (2026-12-24, the test's docstring)
PRODUCTION_END_ERROR = 5e-6


#: small scenes: one Numba thread (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("one_numba_thread")


def pulse(kind: str, end: str, t_end_s: float) -> dict:
    """The series row at ``t_end_s`` of a square pulse of ``kind`` into the ``end``, with
    the dashpot's share of the dissipation, and ``left_after_pass``: the kinetic +
    elastic energy when the pulse has gone through the end (its tail 20 µm past: a
    reflection would still be in the strip, 40 µm from the free left end)."""
    direction, v = PULSES[kind]
    cfg = load_config(
        None,
        [*STRIP, f"loading.piston_direction={direction}", f"loading.velocity_m_s={v}",
         f'loading.right_boundary="{end}"'],
    )  # fmt: skip
    sim = Simulation(build_sample(cfg)[0], cfg)
    c_l, c_t = wave_speeds(cfg)
    c = c_l if direction == "x" else c_t
    passed = cfg.loading.pulse_duration_s + (cfg.lattice.length_m + 20e-6) / c
    sim.advance(round(passed / sim.dt_s))
    first = sim.diagnostics()
    sim.advance(round(t_end_s / sim.dt_s) - sim.step)
    assert sim.drive.release_step < sim.step and not sim.drive.held
    return sim.diagnostics() | {
        "dashpot_j": sim.state.accumulator("dashpot_j"),
        "friction_j": sim.state.accumulator("friction_j"),
        "last_dissipated_j": sim.state.accumulator("last_dissipated_j"),
        "left_after_pass": first["kinetic_energy_j"] + first["elastic_energy_j"],
    }


@pytest.mark.parametrize("kind", list(PULSES))
def test_the_dashpot_absorbs_an_elastic_pulse(kind):
    """As the pulse has gone through the end, what is left in the strip (a reflection and
    the dispersive tail still on its way) is under 1 % of the input: measured 4.6e-3
    (longitudinal) and 5.1e-3 (transverse, where only the ρ c_T damping acts); with the
    dashpot's two impedances swapped, 5.5 % for both ((c_L - c_T)² / (c_L + c_T)² = 5 %
    reflected at once). 100 ns
    after (several crossings of the tail) the dashpot holds the input (the piston's work,
    its kinetic energy at the release included) to 1e-3: measured 5.9e-4 and 5.9e-4
    left in the strip; the ledger closes to 5.5e-5 and 5.3e-5 (4e-5 with the dashpot
    booked at the half step, before 2026-12-24)."""
    d = pulse(kind, "absorbing", 100e-9)
    put_in = d["work_done_j"]
    assert d["broken_bonds"] == 0 and d["initial_kinetic_energy_j"] == 0
    assert d["left_after_pass"] < 1e-2 * put_in, d["left_after_pass"] / put_in
    assert d["dashpot_j"] == pytest.approx(put_in, rel=1e-3)
    assert d["friction_j"] == 0  # no contact, no friction: the dashpot's alone, half of
    # its last step left out (at a step boundary half of that step's force is applied)
    assert d["dissipated_energy_j"] == d["dashpot_j"] - 0.5 * d["last_dissipated_j"]
    assert d["kinetic_energy_j"] + d["elastic_energy_j"] < 1e-3 * put_in
    assert abs(d["unaccounted_energy_j"]) < 1e-4 * put_in


@pytest.mark.parametrize("kind", list(PULSES))
def test_a_free_end_keeps_the_pulse(kind):
    """The control: a free end reflects the pulse, nothing is absorbed (the longitudinal
    pulse comes back as tension and spalls the strip, 4 % of the input)."""
    d = pulse(kind, "free", 30e-9)
    assert d["dashpot_j"] == 0
    assert d["kinetic_energy_j"] + d["elastic_energy_j"] > 0.9 * d["work_done_j"]


def test_the_production_setting_on_a_dense_strip(tmp_path):
    """configs/dense_piston.toml under the production preset (scaled to a 100 um strip,
    40 ns): the overlay gives the shipped settings; the sustained 100 m/s piston holds
    σxx = ρ c_L v_p at the face (measured within 0.12 % from 2 ns until the echo of the
    sample / trap contact interface comes back, which rings it by 1.9 %), the front
    crosses the contact interface into the trap (the rear moves on at v_p: measured
    mean 1.003 v_p, ringing within 3 %) and reaches the dashpot; no bond breaks; the
    ledger closes to the integration error at dt 0.9 x (measured -3.56e-3 of the input
    at 1 ns, -1.15e-3 at 3 ns, -4.6e-6 at the end, after the dashpot took 31 % of the
    input; -8.3e-4, -2.6e-4 and -3.5e-6 at dt 0.45 x; at the end -6.5e-4 while the
    ledger booked the dashpot and friction at the half step, and -9.8e-4 at the full step
    with the whole last step counted: both first-order errors, before 2026-12-24;
    asserted below PRODUCTION_END_ERROR = 5e-6 at the end, 8 % above the -4.63e-6
    measured 2026-12-24 on one thread: a tripwire on this run's end row, which falls
    where the ringing residual is small (-3.0e-5 at 37 ns, -9.6e-6 at 34 ns); the
    row at 23 ns, right after a pair-list rebuild, read +2.8e-3 until elastic_energy
    recomputed the pair contacts' energy: the test after this one)."""
    cfg = load_config(
        [ROOT / "configs" / "dense_piston.toml", ROOT / "configs" / "presets" / "production.toml"],
        ["lattice.length_m=100e-6", "lattice.width_m=5.2e-6", "run.duration_s=40e-9",
         "output.frame_interval_s=10e-9"],
    )  # fmt: skip
    ld = cfg.loading
    assert (ld.trap_length_m, ld.right_boundary) == (1e-4, "absorbing")
    assert cfg.run.dt_safety == 0.9 == cfg.contact.friction_cap_time
    out = tmp_path / "run"
    result, rows = run_rows(cfg, out)
    assert result.status == "completed"
    sample = json.loads((out / "sample.json").read_text())
    c_l, _ = wave_speeds(cfg)
    sigma = cfg.material.density_kg_m3 * c_l * ld.velocity_m_s
    area = sample["width_m"] * sample["thickness_m"]
    t = np.array([r["time_s"] for r in rows])
    face = np.array([-r["piston_force_n"] / area for r in rows])
    echo = 2 * cfg.lattice.length_m / c_l  # from the sample / trap contact interface
    assert np.abs(face[(t > 2e-9) & (t < echo)] / sigma - 1).max() < 0.01
    assert np.abs(face[t > echo] / sigma - 1).max() < 0.025
    crossed = t > 1.5 * cfg.lattice.length_m / c_l
    rear = np.array([r["rear_velocity_m_s"] for r in rows])[crossed] / ld.velocity_m_s
    assert abs(rear.mean() - 1) < 0.01 and np.abs(rear - 1).max() < 0.04
    last = rows[-1]
    assert last["broken_bonds"] == 0
    assert last["dissipated_energy_j"] > 0.2 * last["work_done_j"]  # the dashpot took it
    error = last["unaccounted_energy_j"] / last["work_done_j"]
    print(f"\n  production strip: unaccounted / input at the end = {error:+.4g}")
    assert abs(error) < PRODUCTION_END_ERROR, f"unaccounted / input = {error:.4g}"


def production_strip() -> Simulation:
    cfg = load_config(
        [ROOT / "configs" / "dense_piston.toml", ROOT / "configs" / "presets" / "production.toml"],
        ["lattice.length_m=100e-6", "lattice.width_m=5.2e-6"],
    )
    return Simulation(build_sample(cfg)[0], cfg)


def test_a_pair_list_rebuild_does_not_change_the_reported_energy():
    """The reported energy is a function of the state: rebuilding the pair list (which
    moves nothing) may not change it. The strip at 20 ns: the sample pressed on the trap
    through their contact interface."""
    sim = production_strip()
    sim.advance(round(20e-9 / sim.dt_s))
    for _ in range(50):  # to a step that ends with a force pass (this very bug otherwise)
        sim.advance(1, keep_pairs=True)
        if float(sim.state.pairs.energy.sum()) > 0:
            break
    assert float(sim.state.pairs.energy.sum()) > 0  # contacts hold energy
    before = sim.elastic_energy()
    sim.stepper.rebuild_pairs(sim.state)
    assert sim.elastic_energy() == pytest.approx(before, rel=1e-12)

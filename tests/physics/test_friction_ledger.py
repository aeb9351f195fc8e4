"""Physics: the energy ledger books the friction's and the dashpot's dissipation as
velocity Verlet does their work, at the full-step velocity v(n+1) = v(n+½) + (Δt/2m)
f(n+1), not at the half-step velocity the forces were evaluated with (docs/model.md §8b;
kernels/integrate.py ``friction_full_step`` and ``dashpot``).

Booked at v(n+½), the ledger counted each force's own deceleration within the step as
dissipated, an error of first order in Δt: on configs/small.toml under the rotational
law at Δt 0.9 x the bound it was −2.0 % of the input (friction 39.1 % of it booked,
36.9 % done), and is +0.25 % at the full step, falling 3.7x and 4.2x as Δt halves
(scripts/studies/friction_ledger_probe.py, docs/results/friction_ledger_probe.jsonl).
Here the dissipation is rebuilt step by step from the forces and compared with what the
run books; the same figures at v(n+½) differ from it, so the tests would fail on the old
booking.
"""

from __future__ import annotations

import numpy as np
import pytest

from lsmshock.config import load_config
from lsmshock.observables import friction_at
from lsmshock.sample import build_sample
from lsmshock.scenes import GEOMETRIES
from lsmshock.solver import Simulation

#: small scenes: one Numba thread (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("one_numba_thread")


def step_and_rebuild(sim: Simulation, steps: int) -> dict:
    """Step one at a time; per step rebuild the friction's and the dashpot's dissipation
    at v(n+½) and at v(n+1) from the forces, beside what the run booked (J)."""
    st, dt = sim.state, sim.dt_s
    h = 0.5 * dt / sim.net.mass_kg
    h_spin = 0.5 * dt / sim.net.spring_law.inertia if sim.net.rotational else 0.0
    record = sim.stepper.drive.record()
    free = ~record.mask.astype(bool)
    dash, c = record.dashpot, record.dashpot_c
    out = dict.fromkeys(
        ("friction_run", "friction_half", "friction_full", "dashpot_run", "dashpot_half",
         "dashpot_full"), 0.0,
    )  # fmt: skip
    for _ in range(steps):
        before = {k: st.accumulator(k) for k in ("friction_j", "dashpot_j")}
        sim.advance(1, keep_pairs=True)
        out["friction_run"] += st.accumulator("friction_j") - before["friction_j"]
        out["dashpot_run"] += st.accumulator("dashpot_j") - before["dashpot_j"]
        v_half = st.v.copy()
        v_half[free] -= h * st.f[free]
        # a pressure plate's V(n+1) = V(n+½) + h_plate (p W t + F_x); a piston's is constant
        plate = 0.5 * dt * record.inv_mass * (record.push + st.f[~free, 0].sum())
        v_half[~free, 0] -= plate
        w_half = st.omega.copy()  # driven particles: ω = 0 at every step
        if sim.net.rotational:
            w_half[free] -= h_spin * st.moment[free]
        ff, mf = friction_at(sim.net, st, sim.stepper, v_half, w_half)
        out["friction_half"] -= dt * (np.sum(ff * v_half) + np.sum(mf * w_half))
        out["friction_full"] -= dt * (np.sum(ff * st.v) + np.sum(mf * st.omega))
        cv = c * v_half[dash]
        out["dashpot_half"] += dt * np.sum(cv * v_half[dash])
        out["dashpot_full"] += dt * np.sum(cv * st.v[dash])
    return out


def test_a_pressure_plates_friction_is_booked_at_its_full_step():
    """The same scene under a 3 GPa pressure plate (its velocity kicked by its own force
    each step): the plate's friction too is booked at its full-step velocity (its part,
    h_plate (p W t + F_x) Σ F_fr,x over the plate, is 1.7e-6 of the friction here,
    measured: 1700x the tolerance, so a booking at the plate's half step fails)."""
    cfg = load_config(None, [*GEOMETRIES["porosity 40 %"], "loading.kind=pressure",
                             "loading.pressure_pa=3e9"])  # fmt: skip
    sim = Simulation(build_sample(cfg)[0], cfg)
    got = step_and_rebuild(sim, 300)
    assert sim.diagnostics()["broken_bonds"] > 100 and got["friction_full"] > 0
    assert got["friction_run"] == pytest.approx(got["friction_full"], rel=1e-9)


@pytest.mark.parametrize("law", ["seed", "rotational"])
def test_friction_is_booked_at_the_full_step(law):
    """The shattering 40 % porous scene under a 300 m/s piston (tests/physics/
    test_tripwires.py's), 300 steps at the default Δt: friction's dissipation as the run
    books it equals its work at v(n+1) rebuilt from the forces, and is not its work at
    v(n+½); with ``output.friction_ledger = "half_step"`` it is the work at v(n+½), and
    the trajectory is the same bit for bit."""
    books, states = {}, {}
    for ledger in ("full_step", "half_step"):
        sets = [*GEOMETRIES["porosity 40 %"], "loading.velocity_m_s=300", f"model.law={law}"]
        cfg = load_config(None, [*sets, f"output.friction_ledger={ledger}"])
        sim = Simulation(build_sample(cfg)[0], cfg)
        books[ledger] = step_and_rebuild(sim, 300)
        states[ledger] = sim.state_sha256()
    got = books["full_step"]
    assert got["friction_full"] > 0
    assert got["friction_run"] == pytest.approx(got["friction_full"], rel=1e-9)
    # the old booking, at v(n+½): 2.6e-3 (seed) and 1.4e-3 (rotational) more (measured)
    assert abs(got["friction_half"] / got["friction_full"] - 1) > 5e-4, got
    half = books["half_step"]
    assert half["friction_run"] == pytest.approx(half["friction_half"], rel=1e-9)
    assert (
        half["friction_half"] == got["friction_half"] and states["half_step"] == states["full_step"]
    )


def test_the_dashpot_is_booked_at_the_full_step():
    """One void under a 3 ns pulse into an absorbing end (the momentum tripwire's
    scene), 1500 steps: what the dashpot absorbed as the run books it is Σ c v(n+½) ·
    v(n+1) Δt, not Σ c v(n+½)² Δt (which differs from it by 5e-5 in this smooth wave,
    by more where the dashpot meets debris)."""
    sets = [*GEOMETRIES["one void"], "loading.velocity_m_s=300", "loading.pulse_duration_s=3e-9",
            "loading.right_boundary='absorbing'"]  # fmt: skip
    sim = Simulation(build_sample(load_config(None, sets))[0], load_config(None, sets))
    got = step_and_rebuild(sim, 1500)
    assert got["dashpot_full"] > 0
    assert got["dashpot_run"] == pytest.approx(got["dashpot_full"], rel=1e-9)
    # a smooth wave: the two bookings differ by 5.0e-5 here (measured), 5e4 x the match
    assert abs(got["dashpot_half"] / got["dashpot_full"] - 1) > 1e-5, got

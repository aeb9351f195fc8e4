"""The capped friction's dissipation booked at the half-step velocity against velocity
Verlet's own work of it, at the full step: what the run books (since 2026-12-24), checked
from the forces.

A step's friction force F_fr(n+1) is evaluated at the half-step velocities w(n+½). The
integrator's work of it is F_fr(n+1) · w(n+1) Δt, at the full-step velocity w(n+1) =
w(n+½) + (Δt/2) Δa (since Σ ½ (F_n + F_{n+1}) · v(n+½) Δt = Σ F_n · v_n Δt); booking
F_fr(n+1) · w(n+½) Δt instead, as lsmshock did before 2026-12-24, counts the friction's
own deceleration within the step as dissipated: an error of first order in Δt, which
the ledger showed as "unaccounted" energy (docs/model.md §8b).

    python scripts/studies/friction_ledger_probe.py [--dt 0.9,0.45,0.225] [--json F]

configs/small.toml under the rotational law (the flyer into the 9.3 % polycrystal of
scripts/studies/ledger_convergence.py) for 30 ns, one step at a time. After each step
the friction force and moment on every particle are rebuilt as the contact forces at
(u(n+1), v(n+½), ω(n+½)) less the same with μ = 0 (observables.friction_at);
v(n+½) = v(n+1) − (Δt/2m) f(n+1). Prints, per Δt, as fractions
of the energy put in: the friction's dissipation as the run books it
(``friction_j``), rebuilt at the half-step velocities (the old booking) and at the
full-step ones (which the run's must equal), and the unaccounted energy of the run and
with the old booking.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from lsmshock.config import load_config
from lsmshock.observables import friction_at
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation

SMALL = Path(__file__).resolve().parents[2] / "configs" / "small.toml"
END_S = 3e-8


def probe(dt_safety: float) -> dict:
    sets = ["model.law=rotational", f"run.dt_safety={dt_safety}", f"run.duration_s={END_S}"]
    cfg = load_config(SMALL, sets)
    sim = Simulation(build_sample(cfg)[0], cfg)
    dt = sim.dt_s
    h = 0.5 * dt / sim.net.mass_kg
    h_spin = 0.5 * dt / sim.net.spring_law.inertia
    free = ~sim.stepper.drive.record().mask.astype(bool)
    booked = half = full = 0.0
    while sim.time_s < END_S:
        before = float(sim.state.acc["friction_j"][0])
        sim.advance(1, keep_pairs=True)
        st = sim.state
        booked += float(st.acc["friction_j"][0]) - before
        v_half = st.v.copy()
        v_half[free] -= h * st.f[free]
        w_half = st.omega.copy()  # driven particles: ω = 0 at every step
        if sim.net.rotational:
            w_half[free] -= h_spin * st.moment[free]
        ff, mf = friction_at(sim.net, st, sim.stepper, v_half, w_half)
        half -= dt * (np.sum(ff * v_half) + np.sum(mf * w_half))
        full -= dt * (np.sum(ff * st.v) + np.sum(mf * st.omega))
    d = sim.diagnostics()
    put_in = d["work_done_j"] + d["initial_kinetic_energy_j"]
    unaccounted = d["unaccounted_energy_j"]
    return {
        "dt_safety": dt_safety,
        "steps": sim.step,
        "time_s": sim.time_s,
        "friction_run_fraction": booked / put_in,
        "friction_half_step_fraction": half / put_in,
        "friction_full_step_fraction": full / put_in,
        "unaccounted_fraction": unaccounted / put_in,
        "unaccounted_half_step_fraction": (unaccounted + booked - half) / put_in,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dt", default="0.9,0.45,0.225")
    ap.add_argument("--json", type=Path, help="also write the JSON lines here")
    args = ap.parse_args(argv)
    lines = []
    for dt in (float(x) for x in args.dt.split(",")):
        rec = probe(dt)
        lines.append(json.dumps(rec))
        print(lines[-1], flush=True)
    if args.json:
        args.json.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

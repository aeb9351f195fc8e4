"""What a run reports, as functions of its State: energies, momentum, damage, stress
(docs/model.md §8), the series.csv row (one list of columns, ``SERIES``) and the health
check between chunks. None of them changes the state.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from lsmshock.config import Run
from lsmshock.element_stress import element_correction, seed_lame
from lsmshock.kernels import bonds as kb
from lsmshock.kernels import contact as kc
from lsmshock.kernels import fast_contact as fc
from lsmshock.kernels import integrate as ki
from lsmshock.kernels import rotational as kr
from lsmshock.network import Network
from lsmshock.state import State

if TYPE_CHECKING:
    from lsmshock.solver import Simulation

_popcount8 = np.array([bin(i).count("1") for i in range(256)], dtype=np.int64)


def positions(net: Network, state: State) -> np.ndarray:
    """Current positions x0 + u (n, 2), m."""
    return net.reference_m + state.u


def kinetic_energy(net: Network, state: State, not_driven: np.ndarray) -> float:
    """½ m Σ |v|² over the particles that are not driven, plus ½ I Σ ω² under the
    rotational law (J)."""
    ke = 0.5 * net.mass_kg * float(ki.velocity_sums(state.v, not_driven)[0])
    if net.rotational:
        ke += 0.5 * net.inertia_kg_m2 * spin_sum(state.omega, not_driven)
    return ke


def spin_sum(omega: np.ndarray, not_driven: np.ndarray) -> float:
    """Σ ω² over the particles that are not driven (rad²/s²), serial (any thread count
    rounds the same)."""
    w = omega[not_driven.astype(bool)]
    return float(np.dot(w, w))


def angular_momentum(net: Network, state: State, not_driven: np.ndarray) -> float:
    """L_z about the origin of the reference frame, orbital m Σ x × v plus spin I Σ ω,
    over the particles that are not driven (kg m²/s). Positions are the unwrapped
    x0 + u (the y period is not folded in), so L is conserved by a free sample."""
    keep = not_driven.astype(bool)
    x = (net.reference_m + state.u)[keep]
    v = state.v[keep]
    orbital = net.mass_kg * float(np.sum(x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]))
    spin = net.inertia_kg_m2 * float(np.sum(state.omega[keep])) if net.rotational else 0.0
    return orbital + spin


def fracture_energy(state: State) -> float:
    """Energy the broken bonds held when they broke, cumulative (J): the rotational law's
    ledger (0 under the seed law, whose per-bond energy is not defined once its
    elements are incomplete)."""
    return float(state.fracture.sum())


def momentum_x(net: Network, state: State, not_driven: np.ndarray) -> float:
    """m Σ v_x over the particles that are not driven (kg m/s)."""
    return net.mass_kg * float(ki.velocity_sums(state.v, not_driven)[1])


def elastic_energy(net: Network, state: State, stepper=None) -> float:
    """The bonds' energy: ½ uᵀ K u = −½ Σ u·f_bond under the seed law (exact while K is
    symmetric, docs/model.md §3a), Σ U under the rotational law (kernels/rotational.py);
    plus the contact energy ½ kn (l − r)²: the broken bonds' of the last step, and the pair
    list's, recomputed at the current positions when ``stepper`` is given (a list rebuilt
    after the last force pass holds no energy yet: reading it would drop the contacts'
    energy from that row), else the last contact pass's (J)."""
    per = np.empty(net.n)
    if net.rotational:
        kr.rotational_energy(state.particles, net.record, net.spring_law, per)
    else:
        kb.bond_energy(state.particles, net.record, per)
    if state.pairs is None:
        contact = 0.0
    elif stepper is not None:
        contact = float(_fresh_pair_pass(state, stepper, want_virial=False).energy.sum())
    else:
        contact = float(state.pairs.energy.sum())
    return float(np.sum(per)) + contact + float(state.slot_energy.sum())


def _fresh_pair_pass(state: State, stepper, want_virial: bool):
    """The pair list's contact pass at the current state into copies of its outputs
    (power, energy, virial); the state is not touched. Returns those copies' PairList."""
    pairs = state.pairs
    c = len(pairs.cand)
    scratch = dataclasses.replace(
        state,
        pairs=pairs._replace(power=np.zeros(c), energy=np.zeros(c), virial=np.zeros((c, 3))),
    )
    if c:
        stepper.contact_forces(
            scratch, np.zeros_like(state.u), want_virial, np.zeros_like(state.moment)
        )
    return scratch.pairs


def broken_counts(net: Network, state: State, bond_class: np.ndarray) -> tuple[int, int]:
    """(broken bonds, broken grain-boundary bonds) over all regions, each bond once."""
    total, gb = kb.count_broken_bonds(
        net.intact0, state.intact, net.neighbour, net.bond_id, bond_class
    )
    return int(total), int(gb)


def damage(net: Network, state: State) -> np.ndarray:
    """Broken bonds / bonds at the start, per particle (0 where it had none), docs/model.md §4."""
    start = _popcount8[net.intact0].astype(np.float64)
    now = _popcount8[state.intact]
    return np.where(start > 0, 1.0 - now / np.maximum(start, 1), 0.0)


def bond_forces_at(
    net: Network, u: np.ndarray, intact: np.ndarray, theta: np.ndarray | None = None
) -> np.ndarray:
    """Bond forces (n, 2) N at displacements ``u`` (n, 2) m (and rotations ``theta`` (n,)
    rad under the rotational law, zero when None) over the ``intact`` bonds, without the
    fracture check (nothing is changed)."""
    b = net.record._replace(thr2=np.full((1, 1), np.inf), uniform_thr=True)
    p = State.at_rest(net, u, intact, theta).particles
    if net.rotational:
        kr.rotational_forces(p, b, net.spring_law, 0.0)
    else:
        kb.bond_forces(p, b)
    return p.f


def friction_at(
    net: Network, state: State, stepper, v: np.ndarray, omega: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The contact friction's force (n, 2) N and moment (n,) N m (size 0 under the seed
    law) on each particle at the state's positions and velocities ``v``, ``omega``: the
    contact forces (broken bonds' and the pair list's) less the same with μ = 0. The
    state is not touched (copies of the contacts' outputs); the spring-slider's
    stretches are read, not advanced. The ledger's check (docs/model.md §8b)."""
    b = net.record
    out = []
    for law in (stepper.law, stepper.law._replace(mu=0.0)):
        f, m = np.zeros_like(state.f), np.zeros_like(state.moment)
        p = state.particles._replace(v=v, omega=omega, f=f, moment=m)
        slots = state.slots._replace(
            power=np.zeros_like(state.slot_power), energy=np.zeros_like(state.slot_energy),
            stick=state.stick.copy(),
        )  # fmt: skip
        kc.slot_contacts(p, b, law, slots, np.zeros((1, 3)), False, stepper.dt_s, False)
        pairs = state.pairs
        if pairs is not None and len(pairs.cand):
            pairs = pairs._replace(
                power=np.zeros_like(pairs.power), energy=np.zeros_like(pairs.energy),
                virial=np.zeros_like(pairs.virial),
            )  # fmt: skip
            kc.contact_forces(p, b, law, pairs, False)
            if len(pairs.fast):
                fc.fast_contacts(p, b, law, pairs, False)
        out.append((f, m))
    (f1, m1), (f0, m0) = out
    return f1 - f0, m1 - m0


def slot_forces(net: Network, state: State) -> np.ndarray:
    """Force on each particle from each of its 6 slots, (n, 6, 2) N (0 where none), under
    either spring law (kernels/bonds.py, kernels/rotational.py)."""
    out = np.zeros((net.n, 6, 2))
    l, law = net.spacing_m, net.spring_law
    for k in range(6):
        on = ((state.intact >> k) & 1).astype(bool)
        j = net.neighbour[on, k]
        d = state.u[j] - state.u[on]
        if not net.rotational:
            out[on, k] = np.einsum("pab,pb->pa", net.blocks[k, net.tri_mask[on, k]], d)
            continue
        r = l * net.directions[k] + d
        dist = np.hypot(r[:, 0], r[:, 1])
        n_k = net.directions[k]
        alpha = np.arctan2(n_k[0] * r[:, 1] - n_k[1] * r[:, 0], r @ n_k)
        half = 0.5 * (state.theta[on] + state.theta[j])
        gamma = (alpha - half + np.pi) % (2 * np.pi) - np.pi
        a = law.kn * (dist - l) / dist
        c = law.ks * l * l * gamma / dist**2
        out[on, k] = a[:, None] * r + c[:, None] * np.stack([-r[:, 1], r[:, 0]], axis=1)
    return out


def stress(sim: Simulation) -> np.ndarray:
    """Stress (xx, yy, xy) per particle, tension positive (Pa), docs/model.md §8a: the
    virial σ_i = (1 / (2 A t)) Σ_j r_ij ⊗ f_ij over bonds and contacts (the rotational
    law's symmetric bond virial); under the seed law the intact triangles contribute
    their FE element stress instead of their bonds' virial (element_stress.py), which
    the bond virial is not. The contact pass runs on copies of the state's outputs."""
    net, state, stepper = sim.net, sim.state, sim.stepper
    w = np.zeros((net.n, 3))
    if net.rotational:
        kr.rotational_virial(state.particles, net.record, net.spring_law, w)
    else:
        kb.bond_virial(state.particles, net.record, w)
        w += element_correction(net, state.u, state.intact, seed_lame(sim.cfg))
    pairs = state.pairs
    if pairs is not None and len(pairs.cand):
        w[pairs.cand] += _fresh_pair_pass(state, stepper, want_virial=True).virial
    slots = state.slots._replace(power=state.slot_power.copy(), energy=state.slot_energy.copy())
    p = state.particles._replace(f=np.zeros_like(state.u), moment=np.zeros_like(state.moment))
    kc.slot_contacts(p, net.record, stepper.law, slots, w, True, stepper.dt_s, False)
    return w / (2 * net.area_m2 * net.thickness_m)


def contact_candidates(state: State) -> int:
    """Particles in the contact search (those missing a bond)."""
    return len(state.pairs.cand) if state.pairs is not None else 0


def impactor_force_x(sim: Simulation) -> float:
    """x force the sample exerts on the piston or flyer (N): the kernel's sum while a
    piston is held, the impactor's summed force after (and for a flyer)."""
    if sim.drive.held:
        return sim.state.accumulator("drive_fx_n")
    return float(np.sum(sim.state.f[sim.loading.impactor, 0]))


def state_sha256(net: Network, state: State) -> str:
    """Hash of the positions and velocities (compare two runs)."""
    h = hashlib.sha256()
    for a in (positions(net, state), state.v):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


class Observed:
    """The observables of one state, each computed at most once (energies feed several
    columns and the health check)."""

    def __init__(self, sim: Simulation):
        self.sim = sim

    @cached_property
    def kinetic_j(self) -> float:
        s = self.sim
        return kinetic_energy(s.net, s.state, s.drive.not_driven)

    @cached_property
    def elastic_j(self) -> float:
        return elastic_energy(self.sim.net, self.sim.state, self.sim.stepper)

    @cached_property
    def broken(self) -> tuple[int, int]:
        return broken_counts(self.sim.net, self.sim.state, self.sim.sample.bond_class)

    @property
    def work_j(self) -> float:
        return self.sim.state.accumulator("work_j")

    @property
    def dissipated_j(self) -> float:
        """Dashpot + friction, each step's force times its full-step velocity, less half
        the last step's: at a step boundary velocity Verlet has applied only the first
        half kick of that step's force (its work over the step is ½ (F_n + F_{n+1}) ·
        v(n+½) Δt), so a whole step of it would over-count by ½ Δt P, an error of first
        order in Δt that does not add up over the run (docs/model.md §8b)."""
        s = self.sim.state
        booked = s.accumulator("dashpot_j") + s.accumulator("friction_j")
        return booked - 0.5 * s.accumulator("last_dissipated_j")

    @property
    def put_in_j(self) -> float:
        return self.work_j + self.sim.kinetic0_j

    @property
    def fracture_j(self) -> float:
        return fracture_energy(self.sim.state)

    def unaccounted_j(self) -> float:
        held = self.kinetic_j + self.elastic_j + self.dissipated_j + self.fracture_j
        return self.work_j + self.sim.kinetic0_j - held

    @cached_property
    def momentum_x(self) -> float:
        s = self.sim
        return momentum_x(s.net, s.state, s.drive.not_driven)

    def unaccounted_momentum_x(self) -> float:
        """p_x − p_x(0) − the drive's impulse − the released piston's momentum − the
        dashpot's impulse (kg m/s): zero but for round-off where forces come in equal and
        opposite pairs (the rotational law, contacts); the seed law's broken elements
        create momentum. NaN after resuming a checkpoint that did not keep the dashpot's
        impulse and the released momentum."""
        s = self.sim.state
        given = s.accumulator("impulse_x_n_s") + s.accumulator("dashpot_impulse_x_n_s")
        given += s.accumulator("released_momentum_x_kg_m_s")
        return self.momentum_x - self.sim.momentum0_x - given

    def rear_velocity(self) -> float:
        rear = self.sim.loading.rear
        return float(self.sim.state.v[rear, 0].mean()) if len(rear) else math.nan


@dataclass(frozen=True)
class Column:
    """A series.csv column: its name (unit in it), what it is, and its value."""

    name: str
    doc: str
    value: Callable[[Observed], float | int]


SERIES: tuple[Column, ...] = (
    Column("time_s", "simulated time", lambda o: o.sim.time_s),
    Column("step", "steps done", lambda o: o.sim.state.step),
    Column(
        "kinetic_energy_j",
        "½ m Σ|v|² (+ ½ I Σω², rotational law) of the particles not driven",
        lambda o: o.kinetic_j,
    ),
    Column(
        "elastic_energy_j",
        "energy of the bonds and contacts (spring friction's stretches included)",
        lambda o: o.elastic_j,
    ),
    Column("work_done_j", "work of the driven particles on the rest", lambda o: o.work_j),
    Column(
        "initial_kinetic_energy_j",
        "kinetic energy at t = 0 (a flyer's)",
        lambda o: o.sim.kinetic0_j,
    ),
    Column(
        "dissipated_energy_j", "energy taken by the dashpot and friction", lambda o: o.dissipated_j
    ),
    Column(
        "fracture_energy_j",
        "energy the broken bonds held when they broke (rotational law; 0 under seed)",
        lambda o: o.fracture_j,
    ),
    Column(
        "unaccounted_energy_j",
        "work + initial kinetic − kinetic − elastic − dissipated − fracture: integration "
        "error, and the seed law's defects",
        lambda o: o.unaccounted_j(),
    ),
    Column("broken_bonds", "bonds broken, all regions, each once", lambda o: o.broken[0]),
    Column("broken_gb_bonds", "grain-boundary bonds broken", lambda o: o.broken[1]),
    Column(
        "momentum_x_kg_m_s",
        "x momentum of the particles not driven",
        lambda o: o.momentum_x,
    ),
    Column(
        "unaccounted_momentum_x_kg_m_s",
        "x momentum − initial − the drive's impulse − the released piston's momentum − "
        "the dashpot's impulse: round-off, and the seed law's created momentum",
        lambda o: o.unaccounted_momentum_x(),
    ),
    Column(
        "piston_force_n",
        "x force of the sample on the piston or flyer",
        lambda o: impactor_force_x(o.sim),
    ),
    Column(
        "rear_velocity_m_s",
        "mean x velocity of the sample's last column",
        lambda o: o.rear_velocity(),
    ),
    Column(
        "contact_candidates",
        "particles in the contact search (missing a bond)",
        lambda o: contact_candidates(o.sim.state),
    ),
)
SERIES_COLUMNS: tuple[str, ...] = tuple(c.name for c in SERIES)


def series_row(obs: Observed) -> dict:
    """One row of series.csv, in ``SERIES`` order."""
    return {c.name: c.value(obs) for c in SERIES}


def health(obs: Observed, run: Run) -> tuple[bool, str]:
    """False with a reason on a non-finite state, a kinetic-energy runaway (past
    run.runaway_factor x the energy put in) or energy created past
    run.energy_creation_limit x the energy put in."""
    s = obs.sim.state
    if not (np.isfinite(s.u).all() and np.isfinite(s.v).all()):
        return False, "non-finite positions or velocities"
    ke = obs.kinetic_j
    if not math.isfinite(ke):
        return False, "non-finite kinetic energy"
    put_in = obs.put_in_j
    limit = run.runaway_factor * max(put_in, 0.0)
    if ke > limit and ke > 0:
        return False, (
            f"kinetic energy {ke:.3g} J exceeds {run.runaway_factor:g}"
            f" x the energy put in ({put_in:.3g} J)"
        )
    held = ke + obs.elastic_j + obs.dissipated_j + obs.fracture_j
    created = held - put_in
    allowed = run.energy_creation_limit * max(put_in, 0.0)
    if put_in > 0 and created > allowed:
        return False, (
            f"kinetic + elastic + dissipated energy {held:.3g} J exceeds the energy put in "
            f"({put_in:.3g} J) by {created / put_in:.2g} x it (run.energy_creation_limit "
            f"= {run.energy_creation_limit:g}): an instability; use a smaller "
            f"run.dt_s or run.dt_safety"
        )
    return True, ""

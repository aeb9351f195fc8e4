"""The stepper: advances a State by velocity Verlet with one time step for its whole life.

The time-step policy (``time_step``) picks Δt from the config and refuses one past the
stability bound; a different Δt is a new Stepper (everything derived from Δt — the
release step of a pulse, the pair-list skin time, the flush-to-zero floor — is made
here, once). One step's order of operations is in kernels/integrate.py; between the
compiled chunks the stepper rebuilds the contact pair list when the kernel asks (a
candidate drifted half its skin, or bonds broke) and releases a pulse's piston at its
step.
"""

from __future__ import annotations

import numpy as np

from lsmshock.config import Config
from lsmshock.contact import PairPolicy, contact_law
from lsmshock.kernels import contact as kc
from lsmshock.kernels import fast_contact as fc
from lsmshock.kernels import integrate as ki
from lsmshock.kernels.records import Stepping
from lsmshock.loading import Drive, Loading
from lsmshock.network import Network
from lsmshock.state import State


class TimeStepTooLarge(ValueError):
    """run.dt_s exceeds the stability bound of the network."""


def time_step(net: Network, cfg: Config) -> float:
    """Δt (s): run.dt_s, or run.dt_safety x the stability bound (docs/model.md §7); refused
    past the bound, or (with friction) past the friction cap's time (kernels/contact.py)."""
    bound = net.stable_dt()
    if cfg.run.dt_s is not None:
        if cfg.run.dt_s > bound:
            raise TimeStepTooLarge(
                f"run.dt_s = {cfg.run.dt_s:g} s exceeds the stability bound "
                f"{bound:.4g} s of this network ({net.bound_formula}); "
                f"use run.dt_s <= {bound:.4g} or leave it unset"
            )
        dt = cfg.run.dt_s
    else:
        dt = cfg.run.dt_safety * bound
    c = cfg.contact
    cap_time_s = c.friction_cap_time * bound
    if c.friction > 0 and dt > cap_time_s * (1 + 1e-12):  # no friction: no cap to outrun
        raise TimeStepTooLarge(
            f"dt = {dt:.4g} s (run.dt_s / run.dt_safety) exceeds contact."
            f"friction_cap_time = {c.friction_cap_time:g} x the bound "
            f"({cap_time_s:.4g} s), the longest step the capped friction is stable at; "
            f"use run.dt_safety <= {c.friction_cap_time:g} or raise "
            f"contact.friction_cap_time (weaker friction at low slip)"
        )
    return dt


class Stepper:
    """Velocity Verlet on ``net`` under ``cfg`` with the step ``dt_s`` (s), which the caller
    chose (``time_step`` for the config's; no bound is checked here); ``dt_s`` is read
    only.

    ``drive`` is the loading's state machine (loading.Drive), ``law`` the contact law and
    ``pair_policy`` how pair lists are built (contact.py), ``control`` the kernels'
    Stepping record.
    """

    def __init__(self, net: Network, loading: Loading, cfg: Config, dt_s: float):
        self.net = net
        self.drive = Drive(loading, cfg, net.mass_kg, dt_s)
        self.law = contact_law(net, cfg, net.stable_dt())
        self.pair_policy = PairPolicy.of(net, cfg, dt_s)
        self.rebuilds = 0  # pair lists built (benchmarks read it)
        #: book the friction at the full step (the contact kernels keep each particle's
        #: friction for kernels/integrate.py friction_full_step), or at the half step
        self.friction_full_step = cfg.output.friction_ledger == "full_step"
        l = net.spacing_m
        self.control = Stepping(
            dt=dt_s,
            u_tiny=1e-24 * l,  # flush-to-zero, kernels/integrate.py
            v_tiny=1e-24 * l / dt_s,
            rebuild_after=cfg.contact.rebuild_after_steps,
        )

    @property
    def dt_s(self) -> float:
        """The time step (s), ``control.dt``: fixed for the stepper's life."""
        return self.control.dt

    @dt_s.setter
    def dt_s(self, value: float) -> None:
        raise AttributeError(
            "Stepper.dt_s is fixed: the drive's release step, the pair-list skin time and "
            "the flush-to-zero floor were derived from it; a different time step is a new "
            "Stepper(net, loading, cfg, dt_s=...) (or Simulation(sample, cfg, dt_s=...))"
        )

    def begin(self, state: State) -> None:
        """Make the initial state ready to step: its pair list, and the contact force of
        regions that touch at t = 0 (the bonds carry none yet)."""
        self.rebuild_pairs(state)
        self.contact_forces(state, state.f)

    def resume(self, state: State) -> None:
        """Make a state restored from a checkpoint ready to step: the drive put where the
        state left it, the pair list built if the checkpoint held none."""
        self.drive.restore(state.step, state.v)
        if state.pairs is None:
            self.rebuild_pairs(state)

    def rebuild_pairs(self, state: State) -> None:
        state.pairs = self.pair_policy.build(self.net, state.particles, state.acc)
        self.rebuilds += 1

    def contact_forces(
        self,
        state: State,
        f: np.ndarray,
        want_virial: bool = False,
        moment: np.ndarray | None = None,
    ) -> None:
        """Add the pair-list contacts (slow and fast) at the current state to ``f`` (and
        their friction torques to ``moment``, the state's when None, under the
        rotational law); the pair list's power, energy (and virial) are written."""
        pairs = state.pairs
        if pairs is None or not len(pairs.cand):
            return
        p = state.particles._replace(f=f, moment=state.moment if moment is None else moment)
        b = self.net.record
        kc.contact_forces(p, b, self.law, pairs, want_virial)
        if len(pairs.fast):
            fc.fast_contacts(p, b, self.law, pairs, want_virial)

    def advance(self, state: State, nsteps: int, keep_pairs: bool = False) -> None:
        """Advance ``state`` by exactly ``nsteps`` steps (one chunk), rebuilding pairs as
        needed and releasing a pulse's piston at its step.

        The pair list is rebuilt first unless ``keep_pairs``: a caller that edited the
        state (u, v, intact) since the last advance needs that. The run loop keeps the
        list between its chunks (it edits nothing, and the checkpoint carries the list),
        so a chunk boundary costs no rebuild of its own.
        """
        if not keep_pairs:
            self.rebuild_pairs(state)
        b, drive = self.net.record, self.drive
        done = 0
        while done < nsteps:
            todo = nsteps - done
            to_release = drive.steps_to_release(state.step)
            if to_release is not None:
                todo = min(todo, to_release)
            k, reason = ki.run_steps(
                todo,
                self.control,
                state.stepping if self.friction_full_step else state.particles,
                b,
                self.net.spring_law,
                self.law,
                state.pairs,
                state.slots,
                drive.record(),
                state.acc,
            )
            done += k
            state.step += k
            if reason == ki.STOP_REBUILD:
                self.rebuild_pairs(state)
            if drive.steps_to_release(state.step) == 0:
                self.release(state)

    def release(self, state: State) -> None:
        """End the square pulse. The driven columns keep their velocity (v_p, or the
        plate's) and move freely; their kinetic energy ½ m Σ|v|² joins the work put in
        (the drive gave it them; the energy balance counts only free particles) and their
        momentum m Σ v is kept as ``released_momentum_*`` (the momentum balance's)."""
        d = self.drive.driven
        m = self.net.mass_kg
        state.acc["work_j"] += 0.5 * m * float(np.sum(state.v[d] ** 2))
        state.acc["released_momentum_x_kg_m_s"] += m * float(np.sum(state.v[d, 0]))
        state.acc["released_momentum_y_kg_m_s"] += m * float(np.sum(state.v[d, 1]))
        # nothing is driven now: the trapezoid of the next step must not reuse the
        # driven set's last force (it booked half of it into the impulse once more)
        state.acc["drive_fx_n"] = 0.0
        state.acc["drive_fy_n"] = 0.0
        self.drive.release()

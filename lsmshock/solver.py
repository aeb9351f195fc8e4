"""A sample under a config, ready to step: the network, the loading, a stepper and the
state, put together.

The jobs live in their own modules: the state (= the checkpoint) in state.py and
io/checkpoint.py, the time-step policy and the stepping in stepper.py (one step's order
in kernels/integrate.py), the pair-list policy in contact.py, the loading's state
machine in loading.py, what is reported in observables.py. A different time step is a
new Simulation (``dt_s``), never an assignment.
"""

from __future__ import annotations

from lsmshock import observables as obs
from lsmshock.config import Config
from lsmshock.loading import build_loading
from lsmshock.network import build_network
from lsmshock.sample import Sample
from lsmshock.state import State
from lsmshock.stepper import Stepper, TimeStepTooLarge, time_step

__all__ = ["Simulation", "TimeStepTooLarge"]


class Simulation:
    """``sample`` under ``cfg`` at t = 0. ``dt_s``: force this step (s) instead of the
    config's (no bound is checked: the caller's choice, as in the stability tests).

    Attributes: ``net`` (network.Network), ``loading`` (loading.Loading), ``stepper``
    (its ``drive`` the loading's state machine), ``state`` (state.State), ``dt_s`` (read
    only),
    ``dt_bound_s`` (the stability bound, s), ``kinetic0_j`` (kinetic energy at t = 0),
    ``momentum0_x`` (x momentum at t = 0, kg m/s: a flyer's).
    """

    def __init__(self, sample: Sample, cfg: Config, dt_s: float | None = None):
        self.sample, self.cfg = sample, cfg
        self.net = build_network(sample, cfg)
        self.loading = build_loading(sample, cfg)
        self.dt_bound_s = self.net.stable_dt()
        dt_s = time_step(self.net, cfg) if dt_s is None else dt_s
        self.stepper = Stepper(self.net, self.loading, cfg, dt_s)
        self.state = State.initial(self.net, self.loading)
        self.kinetic0_j = obs.kinetic_energy(self.net, self.state, self.drive.not_driven)
        self.momentum0_x = obs.momentum_x(self.net, self.state, self.drive.not_driven)
        self.stepper.begin(self.state)

    @property
    def dt_s(self) -> float:
        """The time step (s), the stepper's: fixed for the Simulation's life."""
        return self.stepper.dt_s

    @dt_s.setter
    def dt_s(self, value: float) -> None:
        raise AttributeError(
            "Simulation.dt_s is fixed: the release step, the pair-list skin time and the "
            "flush-to-zero floor were derived from it; a different time step is a new "
            "Simulation(sample, cfg, dt_s=...)"
        )

    @property
    def drive(self):
        """The loading's state machine (loading.Drive)."""
        return self.stepper.drive

    @property
    def step(self) -> int:
        return self.state.step

    @property
    def time_s(self) -> float:
        return self.state.step * self.dt_s

    def advance(self, nsteps: int, keep_pairs: bool = False) -> None:
        """Advance by ``nsteps`` steps (Stepper.advance)."""
        self.stepper.advance(self.state, nsteps, keep_pairs)

    def restore(self, state: State) -> None:
        """Continue from ``state`` (a checkpoint's, io/checkpoint.py)."""
        self.state = state
        self.stepper.resume(state)

    def observed(self) -> obs.Observed:
        """The observables of the current state (computed on demand, once each)."""
        return obs.Observed(self)

    def diagnostics(self) -> dict:
        """One row of series.csv (observables.SERIES)."""
        return obs.series_row(self.observed())

    def healthy(self, row: dict | None = None) -> tuple[bool, str]:
        """observables.health of the current state; ``row``: its diagnostics, if taken
        (their energies are then not computed again)."""
        o = self.observed()
        if row is not None:
            o.kinetic_j, o.elastic_j = row["kinetic_energy_j"], row["elastic_energy_j"]
        return obs.health(o, self.cfg.run)

    # the observables most callers want, of the current state (observables.py)
    def positions(self):
        return obs.positions(self.net, self.state)

    def kinetic_energy(self) -> float:
        return obs.kinetic_energy(self.net, self.state, self.drive.not_driven)

    def elastic_energy(self) -> float:
        return obs.elastic_energy(self.net, self.state, self.stepper)

    def momentum_x(self) -> float:
        return obs.momentum_x(self.net, self.state, self.drive.not_driven)

    def broken_counts(self) -> tuple[int, int]:
        return obs.broken_counts(self.net, self.state, self.sample.bond_class)

    def damage(self):
        return obs.damage(self.net, self.state)

    def stress(self):
        """Per-particle virial stress (n, 3) Pa (observables.stress)."""
        return obs.stress(self)

    def state_sha256(self) -> str:
        return obs.state_sha256(self.net, self.state)

"""The state of a run: everything stepping changes, and exactly what a checkpoint holds
(io/checkpoint.py writes and reads it, one reader per format version), plus one step's
friction scratch, which is zero between steps.

SI units. n particles. The kernels see the state through two records (kernels/
records.py), built here: ``particles`` (u, v, f, intact) and ``slots`` (the contacts of
broken bonds).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lsmshock.kernels.records import PairList, Particles, SlotContacts, new_accumulators
from lsmshock.loading import Loading
from lsmshock.network import Network

ARRAYS = ("u", "v", "f", "intact", "acc", "slot_power", "slot_energy", "stick")
#: the rotational law's arrays: size n under it, size 0 under the seed law
SPIN = ("theta", "omega", "moment", "fracture")
#: State's fields that are not state: one step's scratch, zero at every step boundary,
#: so not in a checkpoint (io/checkpoint.py) and started at zero by a reader
SCRATCH = ("friction",)


@dataclass(eq=False)
class State:
    """The dynamic state at a step boundary (the velocity-Verlet state: u, v, f at one
    time).

    u, v, f (n, 2) displacement (m), velocity (m/s), force (N); intact (n,) u1 bitmask of
    the slots whose bond holds; acc the accumulators (records.ACC_DTYPE, shape (1,));
    slot_power (n,) W and slot_energy (n,) J of the contacts of broken bonds at the
    last step; stick (n, 6) the spring-slider stretches (m, zero under the capped law);
    pairs the contact pair list as it stands, so that a resumed run rebuilds where an
    uninterrupted one does (None: to be built, as after an old checkpoint without one).
    Under the rotational law (size n; size 0 under the seed law): theta (n,) rotation
    (rad), omega (n,) angular velocity (rad/s), moment (n,) the last step's moment
    (N m), fracture (n,) energy released by broken bonds, cumulative (J).

    One field is not state (``SCRATCH``): ``friction`` (n, 3), the friction scratch of
    the step being taken (``stepping``), all zeros at every step boundary, so a
    checkpoint leaves it out and a restored state starts it at zero.

    The kernels' Particles record is built here only (``particles``); a pass at other
    displacements than a run's (observables.bond_forces_at) takes a scratch State
    (``at_rest``).
    """

    step: int
    u: np.ndarray
    v: np.ndarray
    f: np.ndarray
    intact: np.ndarray
    acc: np.ndarray
    slot_power: np.ndarray
    slot_energy: np.ndarray
    stick: np.ndarray
    pairs: PairList | None = None
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    omega: np.ndarray = field(default_factory=lambda: np.zeros(0))
    moment: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fracture: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the friction's force and moment within one step (n, 3): scratch, zero between
    #: steps, so not in the checkpoint (records.Particles.friction)
    friction: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self) -> None:
        if self.friction.shape != (len(self.u), 3):
            self.friction = np.zeros((len(self.u), 3))

    @classmethod
    def initial(cls, net: Network, loading: Loading) -> State:
        """At rest and intact, but for the initial velocities (a flyer) and the driven
        columns at their drive velocity; no force yet."""
        state = cls.at_rest(net, np.zeros((net.n, 2)), net.intact0)
        state.v = loading.v0.copy()
        state.v[loading.driven] = loading.v_drive
        return state

    @classmethod
    def at_rest(
        cls, net: Network, u: np.ndarray, intact: np.ndarray, theta: np.ndarray | None = None
    ) -> State:
        """At displacements ``u`` (n, 2) m (the array itself) with the bonds ``intact``
        (a copy) and, under the rotational law, the rotations ``theta`` (n,) rad (the
        array itself; zero when None), at rest, with no force, step 0 and zeroed
        accumulators: the start of a run (``initial``) or a scratch state for a pass
        that reports without stepping (observables.bond_forces_at)."""
        n = net.n
        spin = {name: np.zeros(n if net.rotational else 0) for name in SPIN}
        if theta is not None and net.rotational:
            spin["theta"] = theta
        return cls(
            step=0,
            u=u,
            v=np.zeros((n, 2)),
            f=np.zeros((n, 2)),
            intact=intact.copy(),
            acc=new_accumulators(),
            slot_power=np.zeros(n),
            slot_energy=np.zeros(n),
            stick=np.zeros((n, 6)),
            **spin,
        )

    @property
    def particles(self) -> Particles:
        """The kernels' view of u, v, f, intact and the rotational law's arrays (the same
        arrays): the one place a Particles record is built (``stepping`` and the
        observables derive theirs from it by ``_replace``)."""
        return Particles(
            u=self.u,
            v=self.v,
            f=self.f,
            intact=self.intact,
            theta=self.theta,
            omega=self.omega,
            moment=self.moment,
            fracture=self.fracture,
        )

    @property
    def stepping(self) -> Particles:
        """``particles`` with the friction scratch that a step books its dissipation
        from (kernels/integrate.py ``friction_full_step``): for stepping only. Any
        other pass of the contact kernels (observables, tests) takes ``particles``,
        whose friction is not kept, so it cannot leave anything in the scratch."""
        return self.particles._replace(friction=self.friction)

    @property
    def slots(self) -> SlotContacts:
        """The kernels' view of the broken-bond contacts (the same arrays)."""
        return SlotContacts(power=self.slot_power, energy=self.slot_energy, stick=self.stick)

    def copy(self) -> State:
        """A deep copy (the arrays and the pair list copied)."""
        pairs = None
        if self.pairs is not None:
            pairs = type(self.pairs)(
                *(x if isinstance(x, tuple) else np.copy(x) for x in self.pairs)
            )
        arrays = {k: np.copy(getattr(self, k)) for k in ARRAYS + SPIN}
        return State(step=self.step, pairs=pairs, **arrays)

    def accumulator(self, name: str) -> float:
        """One accumulator (records.ACC_DTYPE names: ``work_j``, ``impulse_x_n_s``, ...)."""
        return self.acc[name][0].item()

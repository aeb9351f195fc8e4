"""The records the kernels read and write: a few named tuples of arrays, and the
accumulators as one typed NumPy record.

Numba compiles (and caches) functions that take NamedTuples of arrays and numbers; a
field is read by name, so no call can swap two floats of a long positional list. Each
record is built in one place (the constructor named in its docstring); tests build
them by keyword.

One rule for the kernels: read a record's arrays into locals before a ``prange`` loop,
one per statement (``u = p.u``), and index the locals inside it. Numba 0.68 compiles
``p.u[i, 0] += x`` inside a ``prange`` body and silently writes nothing; it does the
same to ``moment[i] = x`` after a four-name unpacking ``u, f, theta, moment = p.u, p.f,
p.theta, p.moment`` (found with the rotational kernel; one name per statement writes).
A serial loop is not affected.

Units SI. n particles, c contact candidates, d driven particles, a dashpot particles.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: A size-0 array: the rotational fields of Particles under the seed law (never written).
NO_SPIN = np.zeros(0)
#: Particles.friction when no step books from it (observables, tests): never written.
NO_FRICTION = np.zeros((0, 3))


class Particles(NamedTuple):
    """What the kernels advance, per particle (built by ``lsmshock.state.State``).

    u (n, 2) f8 displacement from the reference position (m); v (n, 2) f8 velocity
    (m/s); f (n, 2) f8 force of the last step (N); intact (n,) u1 bitmask of the
    slots whose bond holds. Under the rotational law (size n, else size 0): theta (n,)
    rotation (rad), omega (n,) angular velocity (rad/s), moment (n,) moment of the last
    step (N m), fracture (n,) energy released by the bonds broken at the particle, half
    per end, cumulative (J).

    friction (n, 3), or size 0 (not kept): the capped friction's force (x, y; N) and
    moment (N m) on each particle in the step being taken, which the contact kernels
    add to and ``kernels.integrate.friction_full_step`` reads and zeroes: scratch of
    one step, zero between steps, not part of the state (``State.stepping``).
    """

    u: np.ndarray
    v: np.ndarray
    f: np.ndarray
    intact: np.ndarray
    theta: np.ndarray = NO_SPIN
    omega: np.ndarray = NO_SPIN
    moment: np.ndarray = NO_SPIN
    fracture: np.ndarray = NO_SPIN
    friction: np.ndarray = NO_FRICTION


class Bonds(NamedTuple):
    """The bond table and the lattice geometry, fixed for a run
    (``lsmshock.network.Network.record``).

    x0 (n, 2) reference positions (m); nbr (n, 6) i4 neighbour per slot (−1: none);
    tri (n, 6) u1 tri-mask per slot; intact0 (n,) u1 slots bonded at the start;
    thr2 twice the thresholds 2 U_s (J), (n, 6) f4 per slot or (1, 1) f8 when
    ``uniform_thr``; blocks (6, 4, 2, 2) seed-law stiffness blocks S (N/m); knks
    (6, 4, 2) their bond-frame (kn, ks) (N/m); dirs (6, 2) slot unit vectors;
    mass (kg) per particle; spacing l (m); width (m), the y period.
    """

    x0: np.ndarray
    nbr: np.ndarray
    tri: np.ndarray
    intact0: np.ndarray
    thr2: np.ndarray
    uniform_thr: bool
    blocks: np.ndarray
    knks: np.ndarray
    dirs: np.ndarray
    mass: float
    spacing: float
    width: float


class SpringLaw(NamedTuple):
    """Which spring law the bonds follow and the rotational law's constants
    (``lsmshock.network.Network.spring_law``).

    rotational: False for "seed" (the FE blocks of Bonds), True for "rotational"
    (kernels/rotational.py); kn, ks (N/m) its normal and shear stiffness, kb (N m/rad)
    its bending stiffness, ks_break (N/m) the shear stiffness the break criterion
    weighs the shear with (w ks, ``model.break_shear_weight``), inertia (kg m²) a
    particle's moment of inertia m l² / 8 (zeros under the seed law). The rotational
    kernel's tables and scratch (all size 0 under the seed law): runs (r, 4) i8 the
    runs of slots k < 3 whose neighbour is i + off, (first, stop, off, k), none
    across a chunk of ``kernels.rotational.CHUNK`` particles, and run_ptr (c + 1,) i8
    where each chunk's runs start in ``runs`` (``lsmshock.network.slot_runs``); work
    (3, n, 4) f8 one row per bond (slot-major); tear (3, n) f8 the chunk's 2 U_s of
    slots 0-2, copied from Bonds.thr2 when it is per slot; half (n, 2) f8 each
    particle's (cos θ/2, sin θ/2).
    """

    rotational: bool
    kn: float
    ks: float
    kb: float
    ks_break: float
    inertia: float
    runs: np.ndarray
    run_ptr: np.ndarray
    work: np.ndarray
    tear: np.ndarray
    half: np.ndarray


class ContactLaw(NamedTuple):
    """Contact of unbonded particles (``lsmshock.contact.contact_law``).

    kn (N/m) normal stiffness, f_n = kn (l − r); mu Coulomb coefficient; c_cap (N s/m)
    the friction cap m / (12 T); kt (N/m) tangential spring of the spring-slider law of
    broken bonds, 0 for the capped law.
    """

    kn: float
    mu: float
    c_cap: float
    kt: float


class CellGrid(NamedTuple):
    """Cells of the slow candidates for the fast ones' search (kernels/fast_contact.py):
    the points of cell q = cy nx + cx are ``order[start[q]:start[q + 1]]`` (built by
    ``cell_grid``; ``NO_GRID`` when no candidate is fast).

    x0 (m) the left edge, cell_w (m) the cells' width in x, nx, ny the cells along x and
    y; start (nx ny + 1,) i8, order (s,) i8 particle indices.
    """

    x0: float
    cell_w: float
    nx: int
    ny: int
    start: np.ndarray
    order: np.ndarray


def cell_grid(x0, cell_w, nx, ny, start, order) -> CellGrid:
    """The one builder of CellGrid: the pair-list build (``lsmshock.contact.PairPolicy
    .build``), the checkpoint's reader, ``fast_contact.fast_grid`` and ``NO_GRID``. The
    scalars as Python float and int (the kernels' types, whatever the caller had)."""
    return CellGrid(
        x0=float(x0), cell_w=float(cell_w), nx=int(nx), ny=int(ny), start=start, order=order
    )


#: the grid when no candidate is fast (one empty cell)
NO_GRID = cell_grid(0.0, 1.0, 1, 1, np.zeros(2, np.int64), np.zeros(0, np.int64))


class PairList(NamedTuple):
    """The contact pair list and its per-candidate outputs (``lsmshock.contact.PairPolicy
    .build``).

    cand (c,) i8 candidate particles; offsets (c + 1,) i8 and partners (p,) i8: the CSR
    partners of each; fast (q,) i8 positions in ``cand`` searched each step in ``grid``;
    ref (c, 2) positions at the build (m); half_skin2 (c,) (half the skin)² (m²);
    outputs of the last contact pass: power (c,) friction power (W), energy (c,)
    contact energy (J), virial (c, 3) Σ r ⊗ f (N m).
    """

    cand: np.ndarray
    offsets: np.ndarray
    partners: np.ndarray
    fast: np.ndarray
    grid: CellGrid
    ref: np.ndarray
    half_skin2: np.ndarray
    power: np.ndarray
    energy: np.ndarray
    virial: np.ndarray


class SlotContacts(NamedTuple):
    """State of the contacts between the ends of broken bonds, per particle (built by
    ``lsmshock.state.State``): power (n,) friction power (W) and energy (n,) contact
    energy (J) of the last step, half per pair; stick (n, 6) the spring-slider's
    tangential stretch (m)."""

    power: np.ndarray
    energy: np.ndarray
    stick: np.ndarray


class Drive(NamedTuple):
    """The driven particles and the absorbing end (``lsmshock.loading.Drive.record``).

    driven (d,) i8 and mask (n,) u1 the particles held at ``velocity`` (2,) (m/s, an
    array: a pressure plate steps it); push (N) the x force p W t on a pressure plate;
    inv_mass (1/kg) 1 / the plate's mass, 0 for a velocity piston; dashpot (a,) i8 the
    absorbing column, dashpot_c (2,) (N s/m) its coefficients along x and y.
    """

    driven: np.ndarray
    mask: np.ndarray
    velocity: np.ndarray
    push: float
    inv_mass: float
    dashpot: np.ndarray
    dashpot_c: np.ndarray


class Stepping(NamedTuple):
    """Fixed numbers of a stepper (``lsmshock.stepper.Stepper``): dt (s); u_tiny (m) and
    v_tiny (m/s) the flush-to-zero floors of kick_drift; rebuild_after the steps between
    the broken-bond checks of the pair list."""

    dt: float
    u_tiny: float
    v_tiny: float
    rebuild_after: int


#: The accumulators carried between chunks and in checkpoints, as one record
#: (``new_accumulators``): energies in J, impulses in N s, forces in N, counts.
ACC_DTYPE = np.dtype(
    [
        ("work_j", "f8"),  # work done by the driven particles on the rest
        ("dashpot_j", "f8"),  # energy absorbed by the dashpot boundary
        ("friction_j", "f8"),  # energy dissipated by contact friction
        ("impulse_x_n_s", "f8"),  # impulse given by the driven particles to the rest
        ("impulse_y_n_s", "f8"),
        ("drive_fx_n", "f8"),  # force on the driven particles at the last step
        ("drive_fy_n", "f8"),
        ("broken_slots", "i8"),  # broken slots since the start (2 per bond)
        ("broken_at_build", "i8"),  # broken slots when the pair list was built
        ("since_build", "i8"),  # steps since the pair list was built
        ("dashpot_impulse_x_n_s", "f8"),  # impulse of the dashpot on the particles
        ("dashpot_impulse_y_n_s", "f8"),
        ("dashpot_fx_n", "f8"),  # the dashpot's force at the last step
        ("dashpot_fy_n", "f8"),
        # the momentum the driven particles carried when a pulse released them
        ("released_momentum_x_kg_m_s", "f8"),
        ("released_momentum_y_kg_m_s", "f8"),
        # the dashpot's and friction's energy booked in the last step: at a step boundary
        # the integrator has applied half of that step's force, so the ledger counts half
        # of it (observables.Observed.dissipated_j, docs/model.md §8b)
        ("last_dissipated_j", "f8"),
    ]
)


def new_accumulators() -> np.ndarray:
    """A zeroed accumulator record, shape (1,): kernels write ``acc[0]["work_j"]`` (by
    name in brackets, which Numba and NumPy, with the JIT off, both accept)."""
    return np.zeros(1, ACC_DTYPE)

"""Velocity-Verlet stepping of the whole network, one compiled chunk of steps at a time.

Order of one step (MODEL.md §7), with h = Δt / 2m:

1. v ← v + h f;  driven particles: v ← v_drive;  u ← u + Δt v (a pressure-driven plate
   first kicks its own velocity: V ← V + (Δt / 2M)(p W t + F_x), ``push`` = p W t,
   ``drive_inv_mass`` = 1/M, 0 for a velocity piston)
2. f ← bond forces (fracture check inside) + contact between the ends of broken bonds
   (from the slot table) + contact of other candidate pairs (pair list; the few fast
   candidates searched afresh, kernels/fast_contact.py) + dashpot −c v
3. v ← v + h f;  driven particles: v ← v_drive
4. accumulate: work of the driven particles −½ (F_n + F_{n+1}) · v_drive Δt and their
   impulse −½ (F_n + F_{n+1}) Δt, dashpot and friction dissipation.

Inside a chunk the closing half kick (3) of one step and the opening one (1) of the next
are one pass, v ← v + 2h f, fused with the drift: two parallel regions per step in a
scene without contact (each region waits for every thread, so fewer is faster on a
shared machine). At the end of a chunk the half kick closes, so the state between chunks
is the velocity-Verlet state (u, v, f at one time). Chunk boundaries depend only on the
step count, so runs stay bitwise reproducible and resumable.

The loop stops early (returning the steps done) when the contact pair list must be
rebuilt: a candidate drifted more than half its skin (``half_skin2``, per candidate), or
bonds broke since the list was built (checked every ``rebuild_after`` steps).
"""

from __future__ import annotations

from numba import prange

from lsmshock.kernels import njit
from lsmshock.kernels.bonds import bond_forces, count_broken_slots
from lsmshock.kernels.contact import contact_forces, max_drift_ratio2, slot_contacts
from lsmshock.kernels.fast_contact import fast_contacts

# slots of the float64 accumulator array ``acc`` carried between chunks (and checkpoints)
ACC_WORK = 0  # work done by the driven particles on the rest (J)
ACC_DASHPOT = 1  # energy absorbed by the dashpot boundary (J)
ACC_FRICTION = 2  # energy dissipated by contact friction (J)
ACC_BROKEN_SLOTS = 3  # broken slots since the start (2 per bond)
ACC_DRIVE_FX = 4  # x force on the driven particles at the last step (N)
ACC_SINCE_BUILD = 5  # steps since the contact pair list was built
ACC_BROKEN_AT_BUILD = 6  # broken slots when the pair list was built
ACC_IMPULSE_X = 7  # impulse given by the driven particles to the rest (N s)
ACC_IMPULSE_Y = 8
ACC_DRIVE_FY = 9  # y force on the driven particles at the last step (N)
N_ACC = 10
STOP_DONE, STOP_REBUILD = 0, 1


@njit(parallel=True)
def kick(v, f, h, driven_mask, v_drive):
    """v ← v + h f, driven particles v ← v_drive."""
    for i in prange(v.shape[0]):
        if driven_mask[i]:
            v[i, 0] = v_drive[0]
            v[i, 1] = v_drive[1]
        else:
            v[i, 0] += h * f[i, 0]
            v[i, 1] += h * f[i, 1]


@njit(parallel=True)
def kick_drift(u, v, f, h, dt, driven_mask, v_drive, u_tiny, v_tiny):
    """v ← v + h f (driven: v ← v_drive), then u ← u + Δt v, in one pass.

    Components below ``u_tiny`` / ``v_tiny`` (set 24 orders of magnitude below the
    lattice's scales) are set to zero: the exponential tail ahead of a front otherwise
    underflows into subnormal numbers, on which every operation is ~50x slower (it
    doubled the cost of a whole step on a 1e6 lattice).
    """
    for i in prange(v.shape[0]):
        for c in range(2):
            if driven_mask[i]:
                vc = v_drive[c]
            else:
                vc = v[i, c] + h * f[i, c]
            vc = vc if abs(vc) > v_tiny else 0.0
            uc = u[i, c] + dt * vc
            v[i, c] = vc
            u[i, c] = uc if abs(uc) > u_tiny else 0.0


@njit()
def velocity_sums(v, not_driven):
    """(Σ |v_i|², Σ v_x,i) over the particles that are not driven (m²/s², m/s): the
    kinetic energy over ½ m and the x momentum over m. Serial, so the sums' rounding is
    the same for any thread count."""
    s2 = 0.0
    sx = 0.0
    for i in range(v.shape[0]):
        if not_driven[i]:
            s2 += v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]
            sx += v[i, 0]
    return s2, sx


@njit()
def _drive_force(f, driven):
    """The force the rest exerts on the driven set."""
    fx = 0.0
    fy = 0.0
    for a in range(driven.shape[0]):
        fx += f[driven[a], 0]
        fy += f[driven[a], 1]
    return fx, fy


@njit()
def _dashpot(v, f, dash_idx, dash_c):
    """f −= c v on the absorbing boundary; returns the power absorbed (W)."""
    p = 0.0
    for a in range(dash_idx.shape[0]):
        i = dash_idx[a]
        f[i, 0] -= dash_c[0] * v[i, 0]
        f[i, 1] -= dash_c[1] * v[i, 1]
        p += dash_c[0] * v[i, 0] ** 2 + dash_c[1] * v[i, 1] ** 2
    return p


@njit()
def run_steps(
    nsteps,
    dt,
    mass,
    x0,
    u,
    v,
    f,
    nbr,
    tri,
    intact,
    intact0,
    thr2,
    uniform_thr,
    blocks,
    knks,
    dirs,
    driven,
    driven_mask,
    v_drive,
    push,
    drive_inv_mass,
    dash_idx,
    dash_c,
    cand,
    offsets,
    partners,
    fast,
    grid_x0,
    cell_w,
    nx,
    ny,
    grid_start,
    grid_order,
    ref,
    half_skin2,
    rebuild_after,
    kn,
    mu,
    c_cap,
    spacing,
    width,
    power,
    cenergy,
    cvirial,
    acc,
    u_tiny,
    v_tiny,
    slot_power,
    slot_energy,
    stick,
    kt,
):
    """Advance up to ``nsteps`` steps in place; returns (steps done, stop reason)."""
    h = 0.5 * dt / mass
    h_plate = 0.5 * dt * drive_inv_mass
    has_contact = cand.shape[0] > 0
    reason = STOP_DONE
    done = nsteps
    v_drive[0] += h_plate * (push + acc[ACC_DRIVE_FX])
    kick_drift(u, v, f, h, dt, driven_mask, v_drive, u_tiny, v_tiny)
    for step in range(nsteps):
        if step > 0:
            v_drive[0] += 2.0 * h_plate * (push + acc[ACC_DRIVE_FX])
            kick_drift(u, v, f, 2.0 * h, dt, driven_mask, v_drive, u_tiny, v_tiny)
        bond_forces(u, nbr, tri, intact, thr2, uniform_thr, blocks, knks, dirs, f)
        acc[ACC_FRICTION] += dt * slot_contacts(
            u,
            v,
            nbr,
            intact0,
            intact,
            dirs,
            kn,
            mu,
            c_cap,
            spacing,
            f,
            slot_power,
            slot_energy,
            cvirial,
            False,
            stick,
            kt,
            dt,
            True,
        )
        if has_contact:
            contact_forces(
                x0,
                u,
                v,
                cand,
                offsets,
                partners,
                nbr,
                intact,
                kn,
                mu,
                c_cap,
                spacing,
                width,
                f,
                power,
                cenergy,
                cvirial,
                False,
            )
            if fast.shape[0] > 0:
                fast_contacts(
                    x0,
                    u,
                    v,
                    cand,
                    fast,
                    grid_x0,
                    cell_w,
                    nx,
                    ny,
                    grid_start,
                    grid_order,
                    nbr,
                    kn,
                    mu,
                    c_cap,
                    spacing,
                    width,
                    f,
                    power,
                    cenergy,
                    cvirial,
                    False,
                )
            acc[ACC_FRICTION] += power.sum() * dt
        acc[ACC_DASHPOT] += _dashpot(v, f, dash_idx, dash_c) * dt
        fx, fy = _drive_force(f, driven)
        mean_fx = 0.5 * (acc[ACC_DRIVE_FX] + fx)  # trapezoid over the step
        mean_fy = 0.5 * (acc[ACC_DRIVE_FY] + fy)
        # v_drive is the drift velocity V(n+½) of the step (constant for a piston)
        acc[ACC_WORK] -= (mean_fx * v_drive[0] + mean_fy * v_drive[1]) * dt
        acc[ACC_IMPULSE_X] -= mean_fx * dt
        acc[ACC_IMPULSE_Y] -= mean_fy * dt
        acc[ACC_DRIVE_FX] = fx
        acc[ACC_DRIVE_FY] = fy
        acc[ACC_SINCE_BUILD] += 1
        if acc[ACC_SINCE_BUILD] % rebuild_after == 0:
            acc[ACC_BROKEN_SLOTS] = count_broken_slots(intact0, intact)
            if acc[ACC_BROKEN_SLOTS] > acc[ACC_BROKEN_AT_BUILD]:
                reason, done = STOP_REBUILD, step + 1
                break
        if has_contact and max_drift_ratio2(x0, u, cand, ref, half_skin2) > 1.0:
            reason, done = STOP_REBUILD, step + 1
            break
    v_drive[0] += h_plate * (push + acc[ACC_DRIVE_FX])
    kick(v, f, h, driven_mask, v_drive)
    acc[ACC_BROKEN_SLOTS] = count_broken_slots(intact0, intact)
    return done, reason

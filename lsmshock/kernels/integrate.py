"""Velocity-Verlet stepping of the whole network, one compiled chunk of steps at a time.

Order of one step (MODEL.md §7):

1. v ← v + (Δt / 2m) f;  driven particles: v ← v_drive
2. u ← u + Δt v
3. f ← bond forces (fracture check inside) + contact forces + dashpot −c v
4. v ← v + (Δt / 2m) f;  driven particles: v ← v_drive
5. accumulate: work of the driven particles −½ (F_n + F_{n+1}) · v_drive Δt and their
   impulse −½ (F_n + F_{n+1}) Δt, dashpot and friction dissipation, broken bonds.

The loop stops early (returning the steps done) when the contact pair list must be
rebuilt: a candidate moved more than half the skin, or bonds broke since the list was
built and ``rebuild_after`` steps have passed.
"""

from __future__ import annotations

from numba import prange

from lsmshock.kernels import njit
from lsmshock.kernels.bonds import bond_forces, count_broken
from lsmshock.kernels.contact import contact_forces, max_drift2

# slots of the float64 accumulator array ``acc`` carried between chunks (and checkpoints)
ACC_WORK = 0  # work done by the driven particles on the rest (J)
ACC_DASHPOT = 1  # energy absorbed by the dashpot boundary (J)
ACC_FRICTION = 2  # energy dissipated by contact friction (J)
ACC_BROKEN_SLOTS = 3  # broken slots since the start (2 per bond)
ACC_DRIVE_FX = 4  # x force on the driven particles at the last step (N)
ACC_SINCE_BUILD = 5  # steps since the contact pair list was built
ACC_BROKE_SINCE_BUILD = 6  # slots broken since the pair list was built
ACC_IMPULSE_X = 7  # impulse given by the driven particles to the rest (N s)
ACC_IMPULSE_Y = 8
ACC_DRIVE_FY = 9  # y force on the driven particles at the last step (N)
N_ACC = 10
STOP_DONE, STOP_REBUILD = 0, 1


@njit(parallel=True)
def kick(v, f, h):
    """v ← v + h f (h = Δt / 2m)."""
    for i in prange(v.shape[0]):
        v[i, 0] += h * f[i, 0]
        v[i, 1] += h * f[i, 1]


@njit(parallel=True)
def drift(u, v, dt):
    """u ← u + Δt v."""
    for i in prange(u.shape[0]):
        u[i, 0] += dt * v[i, 0]
        u[i, 1] += dt * v[i, 1]


@njit()
def _drive(v, f, driven, v_drive):
    """Impose the driven velocity; return the force the rest exerts on the driven set."""
    fx = 0.0
    fy = 0.0
    for a in range(driven.shape[0]):
        v[driven[a], 0] = v_drive[0]
        v[driven[a], 1] = v_drive[1]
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
    thr,
    uniform_thr,
    blocks,
    knks,
    dirs,
    driven,
    v_drive,
    dash_idx,
    dash_c,
    cand,
    offsets,
    partners,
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
    n_broke,
    acc,
):
    """Advance up to ``nsteps`` steps in place; returns (steps done, stop reason)."""
    h = 0.5 * dt / mass
    has_contact = cand.shape[0] > 0
    for step in range(nsteps):
        kick(v, f, h)
        _drive(v, f, driven, v_drive)
        drift(u, v, dt)
        bond_forces(u, nbr, tri, intact, thr, uniform_thr, blocks, knks, dirs, f, n_broke)
        broke = count_broken(n_broke)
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
        absorbed = _dashpot(v, f, dash_idx, dash_c)
        kick(v, f, h)
        fx, fy = _drive(v, f, driven, v_drive)
        mean_fx = 0.5 * (acc[ACC_DRIVE_FX] + fx)  # trapezoid over the step
        mean_fy = 0.5 * (acc[ACC_DRIVE_FY] + fy)
        acc[ACC_WORK] -= (mean_fx * v_drive[0] + mean_fy * v_drive[1]) * dt
        acc[ACC_IMPULSE_X] -= mean_fx * dt
        acc[ACC_IMPULSE_Y] -= mean_fy * dt
        acc[ACC_DRIVE_FX] = fx
        acc[ACC_DRIVE_FY] = fy
        acc[ACC_DASHPOT] += absorbed * dt
        if has_contact:
            acc[ACC_FRICTION] += power.sum() * dt
        acc[ACC_BROKEN_SLOTS] += broke
        acc[ACC_BROKE_SINCE_BUILD] += broke
        acc[ACC_SINCE_BUILD] += 1
        if acc[ACC_BROKE_SINCE_BUILD] > 0 and acc[ACC_SINCE_BUILD] >= rebuild_after:
            return step + 1, STOP_REBUILD
        if has_contact and max_drift2(x0, u, cand, ref) > half_skin2:
            return step + 1, STOP_REBUILD
    return nsteps, STOP_DONE

"""Velocity-Verlet stepping of the whole network, one compiled chunk of steps at a time.

Order of one step (docs/model.md §7), with h = Δt / 2m:

1. v ← v + h f;  driven particles: v ← v_drive;  u ← u + Δt v (a pressure-driven plate
   first kicks its own velocity: V ← V + (Δt / 2M)(p W t + F_x), ``drive.push`` = p W t,
   ``drive.inv_mass`` = 1/M, 0 for a velocity piston)
2. f ← bond forces (fracture check inside) + contact between the ends of broken bonds
   (from the slot table) + contact of other candidate pairs (pair list; the few fast
   candidates searched afresh, kernels/fast_contact.py) + dashpot −c v
3. v ← v + h f;  driven particles: v ← v_drive
4. accumulate: work of the driven particles −½ (F_n + F_{n+1}) · v_drive Δt and their
   impulse −½ (F_n + F_{n+1}) Δt, the dashpot's impulse ½ (D_n + D_{n+1}) Δt (D its
   force on the particles), dashpot and friction dissipation.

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
from lsmshock.kernels.contact import contact_forces, slot_contacts
from lsmshock.kernels.fast_contact import fast_contacts
from lsmshock.kernels.pairs import max_drift_ratio2
from lsmshock.kernels.rotational import rotational_forces, spin_kick, spin_kick_drift

STOP_DONE, STOP_REBUILD = 0, 1


@njit(parallel=True)
def kick(p, drive, h):
    """v ← v + h f, driven particles v ← v_drive (``p``: Particles, ``drive``: Drive)."""
    v = p.v
    f = p.f
    driven_mask = drive.mask
    v_drive = drive.velocity
    for i in prange(v.shape[0]):
        if driven_mask[i]:
            v[i, 0] = v_drive[0]
            v[i, 1] = v_drive[1]
        else:
            v[i, 0] += h * f[i, 0]
            v[i, 1] += h * f[i, 1]


@njit(parallel=True)
def kick_drift(p, drive, h, ctl):
    """v ← v + h f (driven: v ← v_drive), then u ← u + Δt v, in one pass (Δt = ctl.dt).

    Components below ``ctl.u_tiny`` / ``ctl.v_tiny`` (set 24 orders of magnitude below
    the lattice's scales) are set to zero: the exponential tail ahead of a front
    otherwise underflows into subnormal numbers, on which every operation is ~50x slower
    (it doubled the cost of a whole step on a 1e6 lattice).
    """
    u = p.u
    v = p.v
    f = p.f
    driven_mask = drive.mask
    v_drive = drive.velocity
    dt = ctl.dt
    u_tiny = ctl.u_tiny
    v_tiny = ctl.v_tiny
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
def drive_force(f, driven):
    """(F_x, F_y), the force the rest exerts on the driven set (N)."""
    fx = 0.0
    fy = 0.0
    for a in range(driven.shape[0]):
        fx += f[driven[a], 0]
        fy += f[driven[a], 1]
    return fx, fy


@njit()
def dashpot(v, f, dash_idx, dash_c):
    """f −= c v on the absorbing boundary; returns the power absorbed Σ c v² (W) and the
    dashpot's force on the particles (−Σ c_x v_x, −Σ c_y v_y) (N)."""
    p = 0.0
    fx = 0.0
    fy = 0.0
    for a in range(dash_idx.shape[0]):
        i = dash_idx[a]
        dx = dash_c[0] * v[i, 0]
        dy = dash_c[1] * v[i, 1]
        f[i, 0] -= dx
        f[i, 1] -= dy
        fx -= dx
        fy -= dy
        p += dash_c[0] * v[i, 0] ** 2 + dash_c[1] * v[i, 1] ** 2
    return p, fx, fy


@njit()
def run_steps(nsteps, ctl, p, b, springs, law, pairs, slots, drive, acc):
    """Advance up to ``nsteps`` steps in place; returns (steps done, stop reason).

    ``ctl`` Stepping, ``p`` Particles, ``b`` Bonds, ``springs`` SpringLaw, ``law``
    ContactLaw, ``pairs`` PairList, ``slots`` SlotContacts, ``drive`` Drive
    (kernels/records.py); ``acc`` the accumulator record (records.ACC_DTYPE, shape (1,)).
    Under the rotational law (θ, ω) take the same kicks and drifts as (u, v), with
    h = Δt / 2I and the moments of kernels/rotational.py.
    """
    dt = ctl.dt
    a = acc[0]
    f = p.f
    v_drive = drive.velocity
    push = drive.push
    h = 0.5 * dt / b.mass
    h_plate = 0.5 * dt * drive.inv_mass
    rotational = springs.rotational
    h_spin = 0.5 * dt / springs.inertia if rotational else 0.0
    has_contact = pairs.cand.shape[0] > 0
    reason = STOP_DONE
    done = nsteps
    v_drive[0] += h_plate * (push + a["drive_fx_n"])
    kick_drift(p, drive, h, ctl)
    if rotational:
        spin_kick_drift(p, drive, h_spin, ctl, b.spacing)
    for step in range(nsteps):
        if step > 0:
            v_drive[0] += 2.0 * h_plate * (push + a["drive_fx_n"])
            kick_drift(p, drive, 2.0 * h, ctl)
            if rotational:
                spin_kick_drift(p, drive, 2.0 * h_spin, ctl, b.spacing)
        if rotational:
            rotational_forces(p, b, springs, dt)
        else:
            bond_forces(p, b)
        a["friction_j"] += dt * slot_contacts(p, b, law, slots, pairs.virial, False, dt, True)
        if has_contact:
            contact_forces(p, b, law, pairs, False)
            if pairs.fast.shape[0] > 0:
                fast_contacts(p, b, law, pairs, False)
            a["friction_j"] += pairs.power.sum() * dt
        power, dfx, dfy = dashpot(p.v, f, drive.dashpot, drive.dashpot_c)
        a["dashpot_j"] += power * dt
        # the dashpot's impulse, trapezoid over the step as velocity Verlet applies it
        a["dashpot_impulse_x_n_s"] += 0.5 * (a["dashpot_fx_n"] + dfx) * dt
        a["dashpot_impulse_y_n_s"] += 0.5 * (a["dashpot_fy_n"] + dfy) * dt
        a["dashpot_fx_n"] = dfx
        a["dashpot_fy_n"] = dfy
        fx, fy = drive_force(f, drive.driven)
        mean_fx = 0.5 * (a["drive_fx_n"] + fx)  # trapezoid over the step
        mean_fy = 0.5 * (a["drive_fy_n"] + fy)
        # v_drive is the drift velocity V(n+½) of the step (constant for a piston)
        a["work_j"] -= (mean_fx * v_drive[0] + mean_fy * v_drive[1]) * dt
        a["impulse_x_n_s"] -= mean_fx * dt
        a["impulse_y_n_s"] -= mean_fy * dt
        a["drive_fx_n"] = fx
        a["drive_fy_n"] = fy
        a["since_build"] += 1
        if a["since_build"] % ctl.rebuild_after == 0:
            a["broken_slots"] = count_broken_slots(b.intact0, p.intact)
            if a["broken_slots"] > a["broken_at_build"]:
                reason, done = STOP_REBUILD, step + 1
                break
        if has_contact and max_drift_ratio2(p, b, pairs) > 1.0:
            reason, done = STOP_REBUILD, step + 1
            break
    v_drive[0] += h_plate * (push + a["drive_fx_n"])
    kick(p, drive, h)
    if rotational:
        spin_kick(p, drive, h_spin)
    a["broken_slots"] = count_broken_slots(b.intact0, p.intact)
    return done, reason

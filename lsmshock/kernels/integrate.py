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
   force on the particles), dashpot and friction dissipation, each at the full-step
   velocity v(n+1) = v(n+½) + (Δt/2m) f(n+1), as the integrator does the work
   (``dashpot``, ``friction_full_step``).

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

import numpy as np
from numba import prange

from lsmshock.kernels import njit
from lsmshock.kernels.bonds import bond_forces, count_broken_slots
from lsmshock.kernels.contact import SUM_BLOCK, contact_forces, slot_contacts
from lsmshock.kernels.fast_contact import fast_contacts
from lsmshock.kernels.pairs import max_drift_ratio2
from lsmshock.kernels.rotational import rotational_forces, spin_kick, spin_kick_drift

STOP_DONE, STOP_REBUILD = 0, 1
ALL_SLOTS = 0b111111  # a particle with all six bonds (contact.ALL_SLOTS)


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
def dashpot(v, f, dash_idx, dash_c, h):
    """f −= c v(n+½) on the absorbing boundary (the last force of the step, so ``f`` is
    then the whole force f(n+1)); returns the power absorbed and the dashpot's force on
    the particles (−Σ c_x v_x, −Σ c_y v_y) (N).

    The power is velocity Verlet's own work of that force, at the full-step velocity
    v(n+1) = v(n+½) + h f(n+1) (h = Δt / 2m): P = Σ c v(n+½) · v(n+1) (W). Booking
    c v(n+½)² instead (h = 0) counts the force's own deceleration within the step as
    absorbed, an error of first order in Δt (docs/model.md §8b).
    """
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
        p += dx * (v[i, 0] + h * f[i, 0]) + dy * (v[i, 1] + h * f[i, 1])
    return p, fx, fy


@njit(parallel=True)
def friction_full_step(p, drive, h, h_spin):
    """What the contact kernels booked of the capped friction's dissipation in this step
    beyond velocity Verlet's own work of it; zeroes ``p.friction`` where it read it.

    The kernels book the pair power F_fr · w(n+½), at the half-step velocities the force
    was evaluated with. The integrator's work of F_fr(n+1) is at the full-step velocity,
    v(n+1) = v(n+½) + h f(n+1) and ω(n+1) = ω(n+½) + h_spin M(n+1) (h = Δt/2m,
    h_spin = Δt/2I), because Σ ½ (F_n + F_{n+1}) · v(n+½) Δt = Σ F_n · v_n Δt: so the
    dissipation of the step is the booked one less

        Σ_i h f_i · F_fr,i + h_spin M_i M_fr,i   (W)

    over the particles that are not driven, with F_fr,i and M_fr,i (``p.friction``) the
    friction's force and moment on i and f_i, M_i its whole force and moment of the
    step. Returns that sum and Σ F_fr,x over the driven particles, whose velocity is the
    drive's: constant for a velocity piston, V(n+1) = V(n+½) + h_plate (p W t + F_x) for a
    pressure plate (x only), so that the caller takes h_plate (p W t + F_x) times it off
    too (0 for a piston, h_plate = 0; driven particles hold ω = 0). Booked
    at w(n+½), the friction's own deceleration within the step counted as dissipated:
    5.7 % of the friction's dissipation on configs/small.toml under the rotational law
    at Δt 0.9 x the bound, an error of first order in Δt (docs/model.md §8b).

    Only particles missing a bond (``intact`` ≠ 0b111111) feel contact friction; their
    entries are read and zeroed, the rest are never written. Summed per block of
    ``contact.SUM_BLOCK`` particles, so the result is the same for any thread count.
    """
    friction = p.friction
    if friction.shape[0] == 0:
        return 0.0, 0.0
    f = p.f
    moment = p.moment
    intact = p.intact
    mask = drive.mask
    spin = moment.shape[0] > 0
    n = f.shape[0]
    blocks = (n + SUM_BLOCK - 1) // SUM_BLOCK
    partial = np.empty(blocks)
    partial_driven = np.empty(blocks)
    for blk in prange(blocks):
        s = 0.0
        sd = 0.0
        for i in range(blk * SUM_BLOCK, min(n, (blk + 1) * SUM_BLOCK)):
            if intact[i] == ALL_SLOTS:
                continue
            fx = friction[i, 0]
            fy = friction[i, 1]
            mz = friction[i, 2]
            if fx == 0.0 and fy == 0.0 and mz == 0.0:  # no friction on i this step
                continue
            if mask[i]:
                sd += fx
            else:
                s += h * (f[i, 0] * fx + f[i, 1] * fy)
                if spin:
                    s += h_spin * moment[i] * mz
            friction[i, 0] = 0.0
            friction[i, 1] = 0.0
            friction[i, 2] = 0.0
        partial[blk] = s
        partial_driven[blk] = sd
    total = 0.0
    driven = 0.0
    for blk in range(blocks):
        total += partial[blk]
        driven += partial_driven[blk]
    return total, driven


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
        slot_power = slot_contacts(p, b, law, slots, pairs.virial, False, dt, True)
        pair_power = 0.0
        if has_contact:
            contact_forces(p, b, law, pairs, False)
            if pairs.fast.shape[0] > 0:
                fast_contacts(p, b, law, pairs, False)
            pair_power = pairs.power.sum()
        power, dfx, dfy = dashpot(p.v, f, drive.dashpot, drive.dashpot_c, h)
        a["dashpot_j"] += power * dt
        # the dashpot's impulse, trapezoid over the step as velocity Verlet applies it
        a["dashpot_impulse_x_n_s"] += 0.5 * (a["dashpot_fx_n"] + dfx) * dt
        a["dashpot_impulse_y_n_s"] += 0.5 * (a["dashpot_fy_n"] + dfy) * dt
        a["dashpot_fx_n"] = dfx
        a["dashpot_fy_n"] = dfy
        fx, fy = drive_force(f, drive.driven)
        # the capped friction's work at the full-step velocity (friction_full_step), the
        # pressure plate's V(n+1) = V(n+½) + h_plate (push + F_x) for the driven; without
        # capped friction this step p.friction holds only zeros (the spring-slider's
        # slot power, of either sign, is its own work and writes no scratch)
        booked = slot_power + pair_power
        if pair_power + (slot_power if law.kt == 0.0 else 0.0) > 0.0:
            free_part, driven_fx = friction_full_step(p, drive, h, h_spin)
            booked -= free_part + h_plate * (push + fx) * driven_fx
        a["friction_j"] += booked * dt
        a["last_dissipated_j"] = (booked + power) * dt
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

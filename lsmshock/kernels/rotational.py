"""The "rotational" spring law: co-rotational bonds between particles that turn
(docs/model.md §3b), gathered per particle with the fracture check.

For slot k of particle i with neighbour j, reference vector r0 = l n_k (length l, angle
φ0 = 60° k) and current vector r = l n_k + u_j − u_i:

    δn = |r| − l                                   normal stretch (m)
    α  = atan2(n_k × r, n_k · r)                   chord rotation, in (−π, π] (rad)
    γ  = wrap(α − (θ_i + θ_j) / 2),  δs = l γ      shear, particle rotation removed (m)
    Δθ = θ_j − θ_i                                 bending (rad)
    U  = ½ kn δn² + ½ ks δs² + ½ kb Δθ²            (J)

and its exact gradient, with n = r / |r| and s = n turned by +90°:

    F_i = kn δn n + ks l δs / |r| s   (N),   M_i = ks l δs / 2 + kb Δθ   (N m)

(F_j = −F_i, M_j = ks l δs / 2 − kb Δθ). A rigid motion changes none of δn, γ, Δθ, so it
carries no force; per bond F_i + F_j = 0 and r × F_j + M_i + M_j = 0, so momentum,
angular momentum (orbital + spin) and energy are conserved whatever breaks. The bond
breaks for good when ½ kn ⟨δn⟩₊² + w ½ ks δs² ≥ U_s, w = ``model.break_shear_weight``
(1/4 by default, so that the shear term is the seed law's ½ ks_seed δs² and one U_s
means one material under both laws: docs/rotational-law.md, "Calibration"). Bending does
not count: kb is a regularising choice, not a material constant, and a crack opens by
stretch and shear.
What it held joins ``p.fracture`` (J, cumulative, half at each end): ½ kn ⟨δn⟩₊² +
½ ks δs² + ½ kb Δθ², all of U but the compressive normal part ½ kn ⟨−δn⟩₊², which the
contact of the broken pair takes over unchanged (kernels/contact.py: f = kn (l − r),
the same kn, so neither the force nor the energy jumps at the break).

How γ is computed: α − (θ_i + θ_j)/2 is the angle of r in the bond's own frame, the
unit vector e = n_k turned by θ̄ = θ_i/2 + θ_j/2, so γ = atan2(e × r, e · r), already in
(−π, π]; cos θ̄ and sin θ̄ come from each particle's (cos θ/2, sin θ/2) (``law.half``,
written once a step by ``fill_half``) by the angle-sum formulas. An intact bond's γ is
small (at most √(2 U_s / ks_break) / l, 0.016 rad with the shipped energies), so the
atan2 is a six-term series there (to 1/32 rad), and so are cos θ/2, sin θ/2 of a particle that has
barely turned (``atan_small``, ``half_turn``): the same numbers as the trigonometric
functions to round-off, at a fraction of their cost (docs/rotational-law.md, "The free
choices, measured": speed). The NumPy twin (tests/reference.py) takes the definition
literally: absolute atan2 of r minus φ0, minus θ̄, wrapped.

The two ends of a bond compute bitwise-equal δn, γ, Δθ² (r_ji = −r_ij and e_ji = −e_ij
exactly, so e · r and e × r are the same products; θ_i + θ_j and the angle sums commute),
so they agree on a break without talking to each other, as in kernels/bonds.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from lsmshock.kernels import njit

#: |angle| (rad) up to which the series below replace the trigonometric functions: the
#: first omitted terms there are below 1e-18 of the result (t¹³/13 for atan up to 1/32,
#: x¹⁰/10! and x¹¹/11! for cos and sin up to 1/16), under the functions' own round-off
#: (about 1e-16).
ATAN_SMALL = 0.03125
SMALL = 0.0625
A3, A5, A7, A9, A11 = -1 / 3, 1 / 5, -1 / 7, 1 / 9, -1 / 11
C2, C4, C6, C8 = -1 / 2, 1 / 24, -1 / 720, 1 / 40320
S3, S5, S7, S9 = -1 / 6, 1 / 120, -1 / 5040, 1 / 362880


@njit(inline=True)
def atan_small(y, x):
    """atan2(y, x) (rad): t − t³/3 + … − t¹¹/11 with t = y / x where x > 0 and |y| ≤ x/32,
    math.atan2 elsewhere."""
    if x > 0.0 and abs(y) <= ATAN_SMALL * x:
        t = y / x
        z = t * t
        return t + t * z * (A3 + z * (A5 + z * (A7 + z * (A9 + z * A11))))
    return math.atan2(y, x)


@njit(inline=True)
def half_turn(theta):
    """(cos θ/2, sin θ/2): their Taylor series to x⁸ and x⁹ (x = θ/2) where |x| ≤ 1/16,
    math.cos and math.sin elsewhere."""
    x = 0.5 * theta
    if abs(x) <= SMALL:
        z = x * x
        c = 1.0 + z * (C2 + z * (C4 + z * (C6 + z * C8)))
        return c, x + x * z * (S3 + z * (S5 + z * (S7 + z * S9)))
    return math.cos(x), math.sin(x)


@njit(parallel=True)
def fill_half(theta, half):
    """(cos θ/2, sin θ/2) of every particle into ``half`` (n, 2)."""
    for i in prange(theta.shape[0]):
        c, s = half_turn(theta[i])
        half[i, 0] = c
        half[i, 1] = s


@njit(inline=True)
def bond_state(u, theta, half, dirs, l, i, j, k):
    """(r_x, r_y, |r|, δn, δs, Δθ) of the bond in slot k of particle i, neighbour j
    (m, m, m, m, m, rad): r = l n_k + u_j − u_i, γ = atan2(e × r, e · r) with e = n_k
    turned by θ_i/2 + θ_j/2 (``half`` from ``fill_half``: module docstring)."""
    nx = dirs[k, 0]
    ny = dirs[k, 1]
    rx = l * nx + (u[j, 0] - u[i, 0])
    ry = l * ny + (u[j, 1] - u[i, 1])
    dist = math.sqrt(rx * rx + ry * ry)
    ci = half[i, 0]
    si = half[i, 1]
    cj = half[j, 0]
    sj = half[j, 1]
    c = ci * cj - si * sj  # cos(θ_i/2 + θ_j/2)
    s = si * cj + ci * sj  # sin(θ_i/2 + θ_j/2)
    ex = c * nx - s * ny
    ey = s * nx + c * ny
    gamma = atan_small(ex * ry - ey * rx, ex * rx + ey * ry)
    return rx, ry, dist, dist - l, l * gamma, theta[j] - theta[i]


@njit(inline=True)
def bond_force(rx, ry, dist, dn, ds, kn, ks, l):
    """F_i (N) of a bond with current vector r, normal stretch ``dn`` and shear ``ds``:
    kn δn n + ks l δs / |r| s = a r + c (−r_y, r_x)."""
    inv = 1.0 / dist
    a = kn * dn * inv
    c = ks * l * ds * inv * inv
    return a * rx - c * ry, a * ry + c * rx


#: Particles per chunk of ``rotational_forces``'s first pass: one thread's unit of work,
#: and what one break sends through the scalar path (docs/rotational-law.md, "Speed").
CHUNK = 256


@njit(inline=True)
def run_slots(p, b, law, uf, hf, wf, tf, lo, hi, off, k):
    """Slot k (< 3) of particles lo..hi−1, whose neighbours are i + off (a run of
    ``law.runs``): F_i, ½ ks l δs and kb Δθ into ``wf`` (``law.work`` flat, (3, n, 4))
    for each slot of the run, intact or not (pass 2 reads the intact ones only). Returns
    how many intact slots of the run need the scalar path: a bond that breaks, or one
    whose γ is outside the series' range (``atan_small``).

    The arithmetic is ``bond_state`` and ``bond_force``'s operation for operation (the
    series branch of ``atan_small``), so the bits are theirs; the form is the one LLVM's
    loop vectorizer takes (four bonds an instruction with AVX2): no branch, 1-D arrays
    (``uf``, ``hf``, ``tf``: u, half and ``law.tear`` flat; a 2-D array's row length is
    a run-time value, and the vectorizer would keep the scalar loop for it), unsigned
    indices (a signed one carries Numba's wrap-around test for negative values)."""
    theta = p.theta
    intact = p.intact
    kn = law.kn
    ks = law.ks
    kb = law.kb
    ks_break = law.ks_break
    l = b.spacing
    uniform = b.uniform_thr
    t2u = b.thr2[0, 0]
    nx = b.dirs[k, 0]
    ny = b.dirs[k, 1]
    one = np.uint64(1)
    row = np.uint64(4 * k * theta.shape[0])
    trow = np.uint64(k * theta.shape[0])
    bit = np.uint8(k)
    n_slow = 0
    for q in range(lo, hi):
        i = np.uint64(q)
        j = np.uint64(q + off)
        rx = l * nx + (uf[j + j] - uf[i + i])
        ry = l * ny + (uf[j + j + one] - uf[i + i + one])
        dist = math.sqrt(rx * rx + ry * ry)
        ci = hf[i + i]
        si = hf[i + i + one]
        cj = hf[j + j]
        sj = hf[j + j + one]
        c = ci * cj - si * sj
        s = si * cj + ci * sj
        ex = c * nx - s * ny
        ey = s * nx + c * ny
        y = ex * ry - ey * rx
        x = ex * rx + ey * ry
        t = y / x
        z = t * t
        gamma = t + t * z * (A3 + z * (A5 + z * (A7 + z * (A9 + z * A11))))
        dn = dist - l
        ds = l * gamma
        dth = theta[j] - theta[i]
        dnp = max(dn, 0.0)
        tearing = kn * dnp * dnp + ks_break * ds * ds  # 2 U_break
        t2 = t2u if uniform else tf[trow + i]
        fast = (x > 0.0) & (abs(y) <= ATAN_SMALL * x) & (tearing < t2)
        n_slow += ((intact[i] >> bit) & np.uint8(1)) & (np.uint8(1) - np.uint8(fast))
        inv = 1.0 / dist
        a = kn * dn * inv
        cs = ks * l * ds * inv * inv
        w = row + (i << np.uint64(2))
        wf[w] = a * rx - cs * ry
        wf[w + one] = a * ry + cs * rx
        wf[w + one + one] = 0.5 * ks * l * ds
        wf[w + one + one + one] = kb * dth
    return n_slow


@njit(inline=True)
def scalar_slots(p, b, law, work, i, dt):
    """Slots 0-2 of particle i one by one, with the fracture check: the bonds of a chunk
    in which ``run_slots`` found a break or a turned bond. Writes (F_i, ½ ks l δs, kb Δθ)
    into ``work[k, i]`` (``law.work``), or, for a bond that breaks, the other end's share
    of the energy and NaN; returns i's intact bits with the broken bonds' cleared and the
    energy released at this end (J). The energy booked at a break: ``rotational_forces``.

    The outputs are an argument and the return value, not the records' fields: written
    through a record's field (``p.intact[i] = …``) inside the parallel loop of the
    caller, Numba 0.68 lost the writes (the serial compilation kept them: numba/numba
    issues 7135 and 10338, open; tests/unit/test_kernels.py looks for such
    writes in every kernel)."""
    u = p.u
    v = p.v
    theta = p.theta
    omega = p.omega
    nbr = b.nbr
    dirs = b.dirs
    l = b.spacing
    kn = law.kn
    ks = law.ks
    kb = law.kb
    half = law.half
    released = 0.0
    bits = p.intact[i]
    for k in range(3):
        if (bits >> k) & 1:
            j = nbr[i, k]
            rx, ry, dist, dn, ds, dth = bond_state(u, theta, half, dirs, l, i, j, k)
            dnp = max(dn, 0.0)
            t2 = b.thr2[0, 0] if b.uniform_thr else b.thr2[i, k]
            tearing = kn * dnp * dnp + law.ks_break * ds * ds  # 2 U_break
            m_shear = 0.5 * ks * l * ds
            m_bend = kb * dth
            if tearing >= t2:
                bits &= ~np.uint8(1 << k)
                # lost at the break: all but the compressive normal force (the contact's)
                lx, ly = bond_force(rx, ry, dist, dnp, ds, kn, ks, l)
                share = 0.25 * (kn * dnp * dnp + ks * ds * ds + kb * dth * dth)
                mine = lx * v[i, 0] + ly * v[i, 1] + (m_shear + m_bend) * omega[i]
                theirs = -(lx * v[j, 0] + ly * v[j, 1]) + (m_shear - m_bend) * omega[j]
                released += share + 0.5 * dt * mine
                work[k, i, 0] = share + 0.5 * dt * theirs
                work[k, i, 1] = np.nan  # broke this step
            else:
                fx, fy = bond_force(rx, ry, dist, dn, ds, kn, ks, l)
                work[k, i, 0] = fx
                work[k, i, 1] = fy
                work[k, i, 2] = m_shear
                work[k, i, 3] = m_bend
    return bits, released


@njit(parallel=True)
def rotational_forces(p, b, law, dt):
    """Write forces ``p.f`` (n, 2) and moments ``p.moment`` (n,); clear the ``p.intact``
    bits of bonds that break and add the energy they held to ``p.fracture`` (n,).
    ``p``: Particles (theta, moment, fracture of size n; v and omega the drift's, at the
    half step), ``b``: Bonds (``b.thr2`` = 2 U_s), ``law``: SpringLaw (kn, ks, kb, the
    break criterion's ks_break, the runs and the scratch), ``dt`` the step (s).

    Two passes, so that each bond's trigonometry is done once: the first takes each bond
    at the end whose slot k < 3 holds it (each bond is slot k < 3 of exactly one end),
    per chunk of ``CHUNK`` particles: the chunk's runs through ``run_slots`` (the vector
    loop, no fracture), then, only if one of its intact bonds breaks or has turned past
    the series, its particles again through ``scalar_slots``, which decides the breaks
    and writes the same bits for the others. The second gathers, per particle, its own
    slots from ``law.work[k, i]`` and slots 3-5 from the neighbour's (F = −F_i,
    M = ½ ks l δs − kb Δθ). Bitwise the same as computing every slot at both ends (the
    operands are the negated ones, module docstring), and no particle is written by two
    threads.

    The energy booked at a break is the bond's at the half step before it, where its
    force stopped acting for velocity Verlet: U + ½ Δt (F·v + M ω) summed over both
    ends with the lost force and moment (U alone, at the step, would leave an error of
    first order in Δt per break in the energy ledger)."""
    f = p.f
    intact = p.intact
    moment = p.moment
    fracture = p.fracture
    nbr = b.nbr
    work = law.work
    tear = law.tear
    runs = law.runs
    run_ptr = law.run_ptr
    n = p.u.shape[0]
    fill_half(p.theta, law.half)
    uf = p.u.reshape(-1)
    hf = law.half.reshape(-1)
    wf = work.reshape(-1)
    tf = tear.reshape(-1)
    for c in prange(run_ptr.shape[0] - 1):  # pass 1, by chunks
        first = c * CHUNK
        stop = min(n, first + CHUNK)
        if not b.uniform_thr:
            for i in range(first, stop):
                for k in range(3):
                    tear[k, i] = b.thr2[i, k]
        n_slow = 0
        for r in range(run_ptr[c], run_ptr[c + 1]):
            lo, hi, off, k = runs[r, 0], runs[r, 1], runs[r, 2], runs[r, 3]
            n_slow += run_slots(p, b, law, uf, hf, wf, tf, lo, hi, off, k)
        if n_slow:
            for i in range(first, stop):
                bits, released = scalar_slots(p, b, law, work, i, dt)
                intact[i] = bits
                fracture[i] += released
    for i in prange(n):  # pass 2: gather
        fx = 0.0
        fy = 0.0
        mz = 0.0
        released = 0.0
        bits = intact[i]
        for k in range(6):
            if (bits >> k) & 1:
                if k < 3:
                    fx += work[k, i, 0]
                    fy += work[k, i, 1]
                    mz += work[k, i, 2] + work[k, i, 3]
                else:
                    j = nbr[i, k]
                    q = k - 3
                    if math.isnan(work[q, j, 1]):
                        bits &= ~np.uint8(1 << k)
                        released += work[q, j, 0]
                    else:
                        fx -= work[q, j, 0]
                        fy -= work[q, j, 1]
                        mz += work[q, j, 2] - work[q, j, 3]
        f[i, 0] = fx
        f[i, 1] = fy
        moment[i] = mz
        intact[i] = bits
        fracture[i] += released


@njit(parallel=True)
def rotational_energy(p, b, law, out):
    """½ Σ_k U over the intact slots of each particle into ``out`` (n,) (J): Σ out is the
    energy of the bonds (each counted half at each end). No fracture check."""
    u = p.u
    intact = p.intact
    theta = p.theta
    nbr = b.nbr
    dirs = b.dirs
    l = b.spacing
    kn = law.kn
    ks = law.ks
    kb = law.kb
    half = law.half
    fill_half(theta, half)
    for i in prange(u.shape[0]):
        e = 0.0
        bits = intact[i]
        for k in range(6):
            if (bits >> k) & 1:
                _, _, _, dn, ds, dth = bond_state(u, theta, half, dirs, l, i, nbr[i, k], k)
                e += 0.25 * (kn * dn * dn + ks * ds * ds + kb * dth * dth)
        out[i] = e


@njit(parallel=True)
def rotational_virial(p, b, law, out):
    """Σ_j sym(r_ij ⊗ F_i) per particle over intact bonds, (xx, yy, xy) into ``out``
    (n, 3) (N m): the symmetric part of the bond virial, the material's stress once
    divided by 2 A t (docs/model.md §8). No fracture check."""
    u = p.u
    intact = p.intact
    theta = p.theta
    nbr = b.nbr
    dirs = b.dirs
    l = b.spacing
    kn = law.kn
    ks = law.ks
    half = law.half
    fill_half(theta, half)
    for i in prange(u.shape[0]):
        sxx = 0.0
        syy = 0.0
        sxy = 0.0
        bits = intact[i]
        for k in range(6):
            if (bits >> k) & 1:
                rx, ry, dist, dn, ds, _ = bond_state(u, theta, half, dirs, l, i, nbr[i, k], k)
                fx, fy = bond_force(rx, ry, dist, dn, ds, kn, ks, l)
                sxx += rx * fx
                syy += ry * fy
                sxy += 0.5 * (rx * fy + ry * fx)
        out[i, 0] = sxx
        out[i, 1] = syy
        out[i, 2] = sxy


@njit(parallel=True)
def spin_kick_drift(p, drive, h_spin, ctl, l):
    """ω ← ω + h M (driven particles: ω ← 0), then θ ← θ + Δt ω, h = Δt / 2I (or Δt / I
    for the fused closing and opening half kicks); Δt = ctl.dt. Values below the
    flush-to-zero floors of kick_drift over l (``ctl.u_tiny / l`` rad, ``ctl.v_tiny /
    l`` rad/s) are set to zero, for the same reason (subnormal numbers ahead of a
    front)."""
    theta = p.theta
    omega = p.omega
    moment = p.moment
    driven_mask = drive.mask
    dt, th_tiny, w_tiny = ctl.dt, ctl.u_tiny / l, ctl.v_tiny / l
    for i in prange(theta.shape[0]):
        w = 0.0 if driven_mask[i] else omega[i] + h_spin * moment[i]
        w = w if abs(w) > w_tiny else 0.0
        th = theta[i] + dt * w
        omega[i] = w
        theta[i] = th if abs(th) > th_tiny else 0.0


@njit(parallel=True)
def spin_kick(p, drive, h_spin):
    """ω ← ω + h M (driven particles: ω ← 0)."""
    omega = p.omega
    moment = p.moment
    driven_mask = drive.mask
    for i in prange(omega.shape[0]):
        omega[i] = 0.0 if driven_mask[i] else omega[i] + h_spin * moment[i]

"""Contact friction with particle spin (the rotational law; docs/model.md §5, §3b).

kernels/contact.py: the relative velocity of the contact points at ± r/2 is
w = v_j − v_i + ½ (ω_i + ω_j) (r_y, −r_x), and the friction's torque ½ r × f_i turns
both particles alike. Stated here: a pair turning rigidly has w = 0 (so it feels no
friction), the pair kernel's forces and moments equal a NumPy twin's to 1e-12 with spin,
and they conserve the cloud's linear and angular momentum (orbital + spin) while the
friction only dissipates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_contact_ledger import pair_twin
from test_kernels import cloud_bonds, pair_list, particles, random_cloud

from lsmshock.kernels.contact import contact_forces, relative_velocity
from lsmshock.kernels.pairs import build_pairs
from lsmshock.kernels.records import ContactLaw


def rigid_pair(turn_rate: float, angle: float):
    """Two particles 0.9 apart at ``angle``, moving and spinning as one rigid body that
    turns at ``turn_rate`` (rad/s) about a point off the pair, and drifts."""
    x = np.array([[0.3, -0.2], [0.3 + 0.9 * math.cos(angle), -0.2 + 0.9 * math.sin(angle)]])
    centre, drift = np.array([2.0, 1.5]), np.array([0.7, -0.4])
    rel = x - centre
    v = drift + turn_rate * np.column_stack([-rel[:, 1], rel[:, 0]])
    return x, v, np.full(2, turn_rate)


@pytest.mark.parametrize("angle", [0.0, 0.4, 2.5, -1.9])
def test_a_pair_turning_rigidly_has_no_contact_point_slip(angle):
    """w = 0 to round-off for a rigid turn with spin; without spin (size-0 ω, the seed
    law's particles) the same motion slips at |Ω| r, the spurious friction of a law whose
    particles cannot turn."""
    turn = 3.0e5
    x, v, omega = rigid_pair(turn, angle)
    r = x[1] - x[0]
    wx, wy = relative_velocity(v, omega, 0, 1, r[0], r[1])
    assert math.hypot(wx, wy) < 1e-12 * turn * 0.9
    wx, wy = relative_velocity(v, np.zeros(0), 0, 1, r[0], r[1])
    assert math.hypot(wx, wy) == pytest.approx(turn * 0.9, rel=1e-12)


def spin_twin(r, w_lin, omega_i, omega_j, kn, mu, cap, spacing):
    """(f_i (2,), moment on each of the two (N m), friction power) of one pair with
    spin, from docs/model.md §5: test_contact_ledger's pair twin evaluated at the
    contact points' relative velocity w, and the torque ½ r × f_i."""
    w = w_lin + 0.5 * (omega_i + omega_j) * np.array([r[1], -r[0]])
    f, power, _, _ = pair_twin(r, w, kn, mu, cap, spacing)
    return f, 0.5 * (r[0] * f[1] - r[1] * f[0]), power


LAW = ContactLaw(kn=2.0, mu=0.3, c_cap=0.5, kt=0.0)


def contact_pass(xy, width, rng, keep_friction=False):
    """One pass of contact_forces with friction over a cloud (every point a candidate,
    reach 1.3) with random v and ω: (v, ω, f, moment, friction or None, pairs,
    (offsets, partners))."""
    n = len(xy)
    v = rng.normal(size=(n, 2))
    omega = rng.normal(scale=4.0, size=n)
    cand = np.arange(n, dtype=np.int64)
    nbr = np.full((n, 6), -1, np.int32)
    offsets, partners = build_pairs(xy, cand, np.full(n, 1.3), width, cand, nbr)
    f, moment = np.zeros((n, 2)), np.zeros(n)
    friction = np.zeros((n, 3)) if keep_friction else None
    pairs = pair_list(cand, offsets, partners)
    p = particles(np.zeros((n, 2)), np.zeros(n, np.uint8), f, v)._replace(
        omega=omega, moment=moment
    )
    if keep_friction:
        p = p._replace(friction=friction)
    contact_forces(p, cloud_bonds(xy, nbr, width), LAW, pairs, False)
    return v, omega, f, moment, friction, pairs, (offsets, partners)


@pytest.fixture(scope="module")
def spinning_cloud():
    """A random cloud (periodic in y) in contact after one pass with spin:
    (xy, width, v, ω, f, moment, pairs, law, (offsets, partners))."""
    xy, width = random_cloud(n=200, seed=8)
    v, omega, f, moment, _, pairs, lists = contact_pass(xy, width, np.random.default_rng(9))
    return xy, width, v, omega, f, moment, pairs, LAW, lists


def test_the_pair_kernels_forces_and_moments_with_spin_match_a_twin(spinning_cloud):
    xy, width, v, omega, f, moment, pairs, law, (offsets, partners) = spinning_cloud
    n = len(xy)
    want_f, want_m, want_p = np.zeros((n, 2)), np.zeros(n), np.zeros(n)
    sliding = 0
    for i in range(n):
        for j in partners[offsets[i] : offsets[i + 1]]:
            r = xy[j] - xy[i]
            r[1] -= width * math.floor(r[1] / width + 0.5)
            if math.hypot(*r) >= 1.0:
                continue
            fi, m, p = spin_twin(r, v[j] - v[i], omega[i], omega[j], law.kn, law.mu,
                                 law.c_cap, 1.0)  # fmt: skip
            want_f[i] += fi
            want_m[i] += m
            want_p[i] += 0.5 * p
            sliding += p > 0
    assert sliding > 100
    np.testing.assert_allclose(f, want_f, rtol=1e-12, atol=1e-12 * np.abs(want_f).max())
    np.testing.assert_allclose(moment, want_m, rtol=1e-12, atol=1e-12 * np.abs(want_m).max())
    np.testing.assert_allclose(pairs.power, want_p, rtol=1e-12, atol=1e-12 * want_p.max())
    # the spin terms matter: the same pass without them gives other forces
    f0 = np.zeros((n, 2))
    contact_forces(particles(np.zeros((n, 2)), np.zeros(n, np.uint8), f0, v),
                   cloud_bonds(xy, np.full((n, 6), -1, np.int32), width), law,
                   pair_list(np.arange(n, dtype=np.int64), offsets, partners), False)  # fmt: skip
    assert np.abs(f0 - f).max() > 1e-3 * np.abs(f).max()


def test_contact_with_spin_conserves_momentum_and_angular_momentum():
    """From the kernel's own outputs, on a cloud no pair of which wraps in y: Σ f = 0 and
    Σ (x × f + M) = 0 about the origin (orbital + spin; the orbital part alone does not
    close), and the friction's power on the particles, Σ (f_fr · v + M_fr ω) of the
    friction force and moment it keeps, is minus what it books as dissipated (> 0)."""
    rng = np.random.default_rng(12)
    n = 200
    xy = np.column_stack([rng.uniform(0, 15, n), rng.uniform(0, 20, n)])
    width = 1e3  # periodic in name only: no pair reaches across
    v, omega, f, moment, friction, pairs, _ = contact_pass(xy, width, rng, keep_friction=True)
    scale = np.abs(f).max() * 20.0  # force x lever arm
    assert np.count_nonzero(pairs.power) > 100
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * scale * n
    orbital = float(np.sum(xy[:, 0] * f[:, 1] - xy[:, 1] * f[:, 0]))
    assert abs(orbital + moment.sum()) < 1e-12 * scale * n
    assert abs(orbital) > 1e-3 * scale  # spin is exchanged: the test can tell
    power_on = float(np.sum(friction[:, :2] * v) + np.sum(friction[:, 2] * omega))
    assert -power_on == pytest.approx(pairs.power.sum(), rel=1e-12)
    assert pairs.power.sum() > 0

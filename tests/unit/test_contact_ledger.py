"""The contact kernels' energy, friction power and virial (the stress of comminuted
material, hence the HEL and Hugoniot of porous runs, the gauges and the τmax maps) against
NumPy twins written here, and the stress of a fully broken, uniformly compressed block,
which is contact alone, against its closed form (docs/model.md §5, §8).

Conventions of kernels/contact.py: for a pair closer than l, r = x_j − x_i, f_i = −kn
(l − r) r̂ + friction; each end books half the pair's friction power and half its energy
½ kn (l − r)²; the virial of i is Σ_j (r_x f_x, r_y f_y, ½ (r_x f_y + r_y f_x)).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_kernels import cloud_bonds, net_and_sample, pair_list, particles, random_cloud

from lsmshock.config import load_config
from lsmshock.kernels.contact import contact_forces, slot_contacts
from lsmshock.kernels.pairs import build_pairs
from lsmshock.kernels.records import ContactLaw, SlotContacts
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation

__all__ = ["net_and_sample"]  # the fixture, imported for pytest


def pair_twin(r, w, kn, mu, cap, spacing):
    """(f_i (2,), friction power, energy, virial (3,)) of one pair, written out."""
    dist = math.hypot(*r)
    nhat = r / dist
    fn = kn * (spacing - dist)
    f = -fn * nhat
    t = w - (w @ nhat) * nhat
    vt = math.hypot(*t)
    power = 0.0
    if vt > 0 and mu > 0:
        ft = min(mu * fn, cap * vt)
        f = f + ft * t / vt
        power = ft * vt
    virial = np.array([r[0] * f[0], r[1] * f[1], 0.5 * (r[0] * f[1] + r[1] * f[0])])
    return f, power, 0.5 * kn * (spacing - dist) ** 2, virial


def test_slot_contacts_energy_power_and_virial_match_a_twin(net_and_sample):
    """The broken bonds' contacts of a sample with a void: per particle the force, half
    of each pair's friction power and energy, and the virial, as the twin gives them; the
    energy sums to ½ kn Σ (l − r)² over the pairs, each counted once."""
    net, _ = net_and_sample
    rng = np.random.default_rng(11)
    l = net.spacing_m
    u = rng.normal(scale=0.05 * l, size=(net.n, 2))
    v = rng.normal(size=(net.n, 2))
    intact = net.intact0 & rng.integers(0, 64, net.n).astype(np.uint8)
    kn, mu, cap = net.contact_kn, 0.3, 1e-3
    f, power, energy = np.zeros((net.n, 2)), np.zeros(net.n), np.zeros(net.n)
    virial = np.zeros((net.n, 3))
    slot_contacts(
        particles(u, intact, f, v),
        net.record,
        ContactLaw(kn=kn, mu=mu, c_cap=cap, kt=0.0),
        SlotContacts(power=power, energy=energy, stick=np.zeros((net.n, 6))),
        virial,
        True,
        1e-11,
        True,
    )
    want_f, want_p, want_e = np.zeros((net.n, 2)), np.zeros(net.n), np.zeros(net.n)
    want_w = np.zeros((net.n, 3))
    pair_energy = 0.0
    for i in range(net.n):
        for k in range(6):
            if not (net.intact0[i] >> k) & 1 or (intact[i] >> k) & 1:
                continue
            j = net.neighbour[i, k]
            r = l * net.directions[k] + u[j] - u[i]
            if math.hypot(*r) >= l:
                continue
            fi, p, e, w = pair_twin(r, v[j] - v[i], kn, mu, cap, l)
            want_f[i] += fi
            want_p[i] += 0.5 * p
            want_e[i] += 0.5 * e
            want_w[i] += w
            pair_energy += 0.5 * e  # seen from both ends
    assert np.count_nonzero(want_e) > 50
    scale = np.abs(want_w).max()
    np.testing.assert_allclose(f, want_f, rtol=1e-12, atol=1e-12 * np.abs(want_f).max())
    np.testing.assert_allclose(power, want_p, rtol=1e-12, atol=1e-12 * want_p.max())
    np.testing.assert_allclose(energy, want_e, rtol=1e-12, atol=1e-12 * want_e.max())
    np.testing.assert_allclose(virial, want_w, rtol=1e-12, atol=1e-12 * scale)
    assert energy.sum() == pytest.approx(pair_energy, rel=1e-12)


def test_pair_contacts_energy_power_and_virial_match_a_twin():
    """The pair list's contacts of a random cloud (periodic in y): per candidate the
    virial, half the friction power and half the energy of its pairs, as the twin gives
    them; the virial's trace is what the normal forces give, −Σ fn r."""
    xy, width = random_cloud(n=200, seed=4)
    n = len(xy)
    v = np.random.default_rng(5).normal(size=(n, 2))
    cand = np.arange(n, dtype=np.int64)
    nbr = np.full((n, 6), -1, np.int32)
    intact = np.zeros(n, np.uint8)
    offsets, partners = build_pairs(xy, cand, np.full(n, 1.3), width, cand, nbr)
    kn, mu, cap = 2.0, 0.3, 0.5
    pairs = pair_list(cand, offsets, partners)
    contact_forces(
        particles(np.zeros((n, 2)), intact, np.zeros((n, 2)), v),
        cloud_bonds(xy, nbr, width),
        ContactLaw(kn=kn, mu=mu, c_cap=cap, kt=0.0),
        pairs,
        True,
    )
    touching = 0
    for a, i in enumerate(cand):
        p_i, e_i, w_i, trace = 0.0, 0.0, np.zeros(3), 0.0
        for j in partners[offsets[a] : offsets[a + 1]]:
            r = xy[j] - xy[i]
            r[1] -= width * math.floor(r[1] / width + 0.5)
            dist = math.hypot(*r)
            if dist >= 1.0:
                continue
            touching += 1
            _, p, e, w = pair_twin(r, v[j] - v[i], kn, mu, cap, 1.0)
            p_i, e_i, w_i = p_i + 0.5 * p, e_i + 0.5 * e, w_i + w
            trace -= kn * (1.0 - dist) * dist
        assert pairs.power[a] == pytest.approx(p_i, rel=1e-12, abs=1e-15), i
        assert pairs.energy[a] == pytest.approx(e_i, rel=1e-12, abs=1e-15), i
        np.testing.assert_allclose(pairs.virial[a], w_i, rtol=1e-12, atol=1e-14)
        assert pairs.virial[a, 0] + pairs.virial[a, 1] == pytest.approx(trace, abs=1e-12)
    assert touching > 100


def test_a_fully_broken_block_carries_its_compression_by_contact_alone():
    """A dense single crystal with every bond broken, compressed homogeneously by ε = 1 %
    along x and at rest: no bond carries anything, the slot contacts of its six lattice
    neighbours carry it all. The x bonds close by l ε and push with kn l ε, the inclined
    ones by l − r, r = l √((1 − ε)²/4 + 3/4), so an interior particle's stress is
    σxx = −[2 kn l ε l (1 − ε) + 4 kn (l − r) (l (1 − ε)/2)² / r] / (2 A t),
    A = (√3/2) l² (observables.stress, docs/model.md §8); σyy from the inclined ones."""
    cfg = load_config(
        None, ["lattice.length_m=20e-6", "lattice.width_m=12e-6", "grains.enabled=false"]
    )
    sim = Simulation(build_sample(cfg)[0], cfg)
    net = sim.net
    eps, l, t = 0.01, net.spacing_m, net.thickness_m
    sim.state.intact[:] = 0
    sim.state.u[:, 0] = -eps * net.reference_m[:, 0]
    sim.state.u[:, 1] = 0.0
    sim.state.v[:] = 0.0
    sim.stepper.rebuild_pairs(sim.state)  # the list of the broken state, as the run has it
    stress = sim.stress()
    kn = net.contact_kn
    r = l * math.sqrt((1 - eps) ** 2 / 4 + 3 / 4)
    area = math.sqrt(3) / 2 * l * l
    sxx = -(2 * kn * l * eps * l * (1 - eps) + 4 * kn * (l - r) * (l * (1 - eps) / 2) ** 2 / r)
    syy = -4 * kn * (l - r) * (math.sqrt(3) / 2 * l) ** 2 / r
    x = net.reference_m[:, 0]
    interior = (x > x.min() + 2 * l) & (x < x.max() - 2 * l)
    assert interior.sum() > 100
    np.testing.assert_allclose(stress[interior, 0], sxx / (2 * area * t), rtol=1e-9)
    np.testing.assert_allclose(stress[interior, 1], syy / (2 * area * t), rtol=1e-9)
    np.testing.assert_allclose(stress[interior, 2], 0.0, atol=1e-9 * abs(sxx / (2 * area * t)))
    # the energy each particle books: half of ½ kn (l − r)² of each of its six contacts
    n = net.n
    energy = np.zeros(n)
    p = sim.state.particles._replace(f=np.zeros((n, 2)))
    slot_contacts(
        p, net.record, sim.stepper.law,
        SlotContacts(power=np.zeros(n), energy=energy, stick=np.zeros((n, 6))),
        np.zeros((n, 3)), False, sim.dt_s, False,
    )  # fmt: skip
    per = 0.5 * (2 * 0.5 * kn * (l * eps) ** 2 + 4 * 0.5 * kn * (l - r) ** 2)
    np.testing.assert_allclose(energy[interior], per, rtol=1e-9)

"""The seed spring law: closed forms, the FE mapping, gradients, invariances."""

from __future__ import annotations

import numpy as np
import pytest
from reference import fe_global_stiffness

from lsmshock.config import load_config
from lsmshock.network import build_network
from lsmshock.observables import bond_forces_at
from lsmshock.sample import build_sample
from lsmshock.springs import (
    TRI_LEFT,
    TRI_RIGHT,
    block_table,
    bond_frame_constants,
    directions,
    interior_constants,
)

E, G, T = 250e9, 104e9, 1e-6


@pytest.mark.parametrize("plane,kn,ks", [("stress", 1.957e5, 1.483e4), ("strain", None, None)])
def test_interior_blocks_are_the_closed_forms(plane, kn, ks):
    table = block_table(E, G, T, plane)
    knks = bond_frame_constants(table)
    kn_c, ks_c = interior_constants(E, G, T, plane)
    if kn is not None:  # docs/model.md §3a quotes these for the model material
        assert kn_c == pytest.approx(kn, rel=1e-3) and ks_c == pytest.approx(ks, rel=1e-3)
    n = directions()
    both = TRI_LEFT | TRI_RIGHT
    for k in range(6):
        s = np.array([-n[k, 1], n[k, 0]])
        assert knks[k, both] == pytest.approx([kn_c, ks_c], rel=1e-12)
        assert abs(n[k] @ table[k, both] @ s) < 1e-9 * kn_c  # diagonal in the bond frame
        assert abs(s @ table[k, both] @ n[k]) < 1e-9 * kn_c


def test_mirrored_slots_are_bitwise_transposes():
    table = block_table(E, G, T, "stress")
    knks = bond_frame_constants(table)
    for k in range(3):
        assert np.array_equal(table[k + 3, TRI_LEFT], table[k, TRI_RIGHT].T)
        assert np.array_equal(table[k + 3, TRI_RIGHT], table[k, TRI_LEFT].T)
        assert np.array_equal(knks[k + 3], knks[k])
    assert np.array_equal(directions()[3:], -directions()[:3])


def test_surface_block_is_half_plus_antisymmetric():
    table = block_table(E, G, T, "stress")
    half = 0.5 * table[0, TRI_LEFT | TRI_RIGHT]
    left = table[0, TRI_LEFT]
    assert np.allclose(0.5 * (left + left.T), half, rtol=0, atol=1e-9 * half[0, 0])
    assert abs(left[0, 1] - left[1, 0]) > 0.01 * half[0, 0]  # really non-symmetric


def porous(plane="stress"):
    cfg = load_config(
        None,
        [
            "lattice.length_m=12e-6",
            "lattice.width_m=10.4e-6",
            "grains.enabled=false",
            f"model.plane={plane}",
            "voids.explicit=[{x_m=6e-6, y_m=5e-6, diameter_m=3.2e-6}]",
        ],
    )
    return build_sample(cfg)[0], cfg


def forces(net, u):
    """Bond forces (n, 2) N at displacements u, nothing broken."""
    return bond_forces_at(net, u, net.intact0)


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_network_forces_equal_global_fe(plane):
    sample, cfg = porous(plane)
    net = build_network(sample, cfg)
    K = fe_global_stiffness(sample, cfg)
    u = np.random.default_rng(0).normal(scale=1e-9, size=(sample.n_particles, 2))
    f_fe = -(K @ u.ravel()).reshape(-1, 2)
    f = forces(net, u)
    assert np.allclose(f, f_fe, rtol=0, atol=1e-9 * np.abs(f_fe).max())


def test_forces_are_minus_the_energy_gradient():
    sample, cfg = porous()
    net = build_network(sample, cfg)
    rng = np.random.default_rng(1)
    u = rng.normal(scale=1e-9, size=(sample.n_particles, 2))

    def energy(uu):
        return -0.5 * float(np.sum(uu * forces(net, uu)))

    f = forces(net, u)
    h = 1e-13
    for i in rng.choice(sample.n_particles, 8, replace=False):
        for c in range(2):
            up, um = u.copy(), u.copy()
            up[i, c] += h
            um[i, c] -= h
            grad = (energy(up) - energy(um)) / (2 * h)
            assert -grad == pytest.approx(f[i, c], rel=1e-5, abs=1e-9 * np.abs(f).max())


def test_translation_gives_no_force():
    sample, cfg = porous()
    net = build_network(sample, cfg)
    u = np.tile([3e-9, -2e-9], (sample.n_particles, 1))
    assert np.abs(forces(net, u)).max() < 1e-12 * 1.957e5 * 3e-9


def test_total_force_vanishes_for_any_displacement():
    # linear momentum: column sums of K are zero, surface blocks included
    sample, cfg = porous()
    net = build_network(sample, cfg)
    u = np.random.default_rng(2).normal(scale=1e-9, size=(sample.n_particles, 2))
    f = forces(net, u)
    assert np.abs(f.sum(axis=0)).max() < 1e-9 * np.abs(f).max()

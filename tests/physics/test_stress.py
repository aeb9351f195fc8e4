"""The per-particle stress is the material's, for both spring laws (docs/model.md §8a):
under homogeneous uniaxial strain and simple shear of a dense patch, every interior
particle's σxx, σyy, σxy equals its law's continuum within 0.5 % of the largest
component, at a strain of 1e-5 and of 2 %.

The continuum of each law: the seed law is linear FE elasticity, so at any strain its
continuum is σ = C ε (λ, μ of the config). The rotational law is geometrically exact, so
at 2 % its continuum is the finite-strain one of its own bond energy (Cauchy-Born): the
Kirchhoff stress τ = sym(P Fᵀ), P = ∂W/∂F of the energy per reference area W(F) of the
homogeneously deformed lattice (the particles' turns held), which its virial over the
reference area is; against the *linear* continuum it is 2.1 % (uniaxial σxx) and 3.1 %
(shear: the second-order normal stress of simple shear) off at 2 %, the law's
nonlinearity, not an error.
"""

from __future__ import annotations

import numpy as np
import pytest

from lsmshock.kernels import rotational as kr
from lsmshock.scenes import strained_patch
from lsmshock.solver import Simulation
from lsmshock.springs import lame

STRAINS = (1e-5, 0.02)


def linear_continuum(cfg, f: np.ndarray, turned: bool = False) -> np.ndarray:
    """σ = C ε (xx, yy, xy) of the small-strain tensor of F (Pa); ``turned``: the stress
    per reference area of that linear material, sym(C ε Fᵀ) (what a virial measures)."""
    lam, mu = lame(cfg.material.youngs_modulus_pa, cfg.material.shear_modulus_pa, "stress")
    e = 0.5 * (f + f.T) - np.eye(2)
    p = lam * np.trace(e) * np.eye(2) + 2 * mu * e
    t = p @ f.T if turned else p
    return np.array([t[0, 0], t[1, 1], 0.5 * (t[0, 1] + t[1, 0])])


def cauchy_born(sim: Simulation, f: np.ndarray, inner: np.ndarray, h: float = 1e-7):
    """sym(P Fᵀ) (xx, yy, xy) with P = ∂W/∂F by central differences, W the rotational
    bond energy per reference area of the interior particles (θ held) (Pa)."""
    net, st = sim.net, sim.state
    x0 = net.reference_m

    def w_of(g: np.ndarray) -> float:
        per = np.empty(net.n)
        p = st.particles._replace(u=x0 @ (g - np.eye(2)).T)
        kr.rotational_energy(p, net.record, net.spring_law, per)
        return float(per[inner].mean()) / (net.area_m2 * net.thickness_m)

    p_mat = np.zeros((2, 2))
    for a in range(2):
        for b in range(2):
            d = np.zeros((2, 2))
            d[a, b] = h
            p_mat[a, b] = (w_of(f + d) - w_of(f - d)) / (2 * h)
    tau = p_mat @ f.T
    return np.array([tau[0, 0], tau[1, 1], 0.5 * (tau[0, 1] + tau[1, 0])])


@pytest.mark.parametrize("strain", STRAINS)
@pytest.mark.parametrize("kind", ["uniaxial", "shear"])
def test_the_seed_laws_stress_is_the_fe_stress(kind, strain):
    """Seed law: the element stress of the intact triangles (element_stress.py) is the
    linear material's at every interior particle, at any strain: C ε per reference area,
    sym(C ε Fᵀ) (equal to C ε within the strain, 1e-5, and 2 % off it at 2 %); the bond
    virial it replaces gives σyy = (λ + μ) ε / 2 instead of λ ε under uniaxial strain."""
    sim, f, inner = strained_patch("seed", kind, strain)
    expected = linear_continuum(sim.cfg, f, turned=True)
    scale = np.abs(expected).max()
    s = sim.stress()[inner]
    assert np.abs(s - expected).max() < 5e-3 * scale
    if kind == "uniaxial":  # what the bond virial alone gives: not the FE stress
        from lsmshock.kernels import bonds as kb

        w = np.zeros((sim.net.n, 3))
        kb.bond_virial(sim.state.particles, sim.net.record, w)
        virial = w[inner] / (2 * sim.net.area_m2 * sim.net.thickness_m)
        lam, mu = lame(250e9, 104e9, "stress")
        assert virial[:, 1].mean() == pytest.approx((lam + mu) * strain / 2, rel=3e-2)
        assert abs(virial[:, 1].mean() - expected[1]) > 0.1 * abs(expected[1])


@pytest.mark.parametrize("strain", STRAINS)
@pytest.mark.parametrize("kind", ["uniaxial", "shear"])
def test_the_rotational_laws_stress_is_its_continuums(kind, strain, capsys):
    """Rotational law: the symmetric bond virial over the reference area equals the
    Cauchy-Born Kirchhoff stress of its own bond energy at every interior particle, at
    1e-5 and at 2 %; at 1e-5 that is the linear continuum's too (within 0.5 %)."""
    sim, f, inner = strained_patch("rotational", kind, strain)
    s = sim.stress()[inner]
    exact = cauchy_born(sim, f, inner)
    linear = linear_continuum(sim.cfg, f)
    scale = np.abs(exact).max()
    assert np.abs(s - exact).max() < 5e-3 * scale
    off_linear = np.abs(s.mean(axis=0) - linear).max() / np.abs(linear).max()
    with capsys.disabled():
        print(f"\n  rotational {kind} {strain:g}: off the linear continuum by {off_linear:.2e}")
    if strain < 1e-3:
        assert np.abs(s - linear).max() < 5e-3 * np.abs(linear).max()
    else:  # the finite-strain continuum differs from the linear one: the test can tell
        assert off_linear > 5e-3

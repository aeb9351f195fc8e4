"""Friction with memory at broken bonds (``contact.friction_law = "spring"``).

The capped Coulomb law has no static friction: below the slip speed μ f_n / c its force
is c |v_t|, so a closed crack under compression creeps under any shear. The spring-slider
keeps, per broken slot, the stretch s of a tangential spring kt: the crack holds a shear
force kt s up to μ f_n, then slips at μ f_n, dissipating μ f_n per unit of slip
(kernels/contact.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import through_checkpoint

from lsmshock.config import ConfigError, load_config
from lsmshock.kernels.contact import slot_contacts
from lsmshock.kernels.records import ContactLaw, Particles, SlotContacts
from lsmshock.network import build_network
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation

SPRING = "contact.friction_law=spring"
STRIP = ["lattice.length_m=40e-6", "lattice.width_m=20e-6", "grains.size_m=5e-6"]


def _net(sets: list[str]):
    cfg = load_config(None, sets)
    return build_network(build_sample(cfg)[0], cfg)


def _call(net, u, v, intact, stick, kt, mu, dt, advance):
    f = np.zeros((net.n, 2))
    power, energy = np.zeros(net.n), np.zeros(net.n)
    p = Particles(u=u, v=v, f=f, intact=intact)
    law = ContactLaw(kn=net.contact_kn, mu=mu, c_cap=1e-3, kt=kt)
    slots = SlotContacts(power=power, energy=energy, stick=stick)
    total = slot_contacts(p, net.record, law, slots, np.zeros((1, 3)), False, dt, advance)
    return f, power, energy, total


def test_the_kernel_matches_the_reference():
    from reference import slot_spring_ref

    net = _net([*STRIP, "voids.explicit=[{x_m=20e-6, y_m=10e-6, diameter_m=6e-6}]"])
    rng = np.random.default_rng(3)
    u = rng.normal(scale=0.05 * net.spacing_m, size=(net.n, 2))
    v = rng.normal(size=(net.n, 2))
    intact = net.intact0 & rng.integers(0, 64, net.n).astype(np.uint8)
    kt, mu, dt = 0.5 * net.contact_kn, 0.3, 1e-10
    # stretches up to 1.5x the Coulomb limit of a 0.05 l overlap: both sticking and slipping
    stick = rng.uniform(-1.5, 1.5, (net.n, 6)) * mu * 0.05 * net.spacing_m * 2
    before = stick.copy()
    f_ref, s_ref, p_ref = slot_spring_ref(
        u, v, net.neighbour, net.intact0, intact, net.directions, net.contact_kn, mu,
        net.spacing_m, before, kt, dt,
    )  # fmt: skip
    f, power, energy, _ = _call(net, u, v, intact, stick, kt, mu, dt, True)
    scale = np.abs(f_ref).max()
    assert scale > 0
    assert np.allclose(f, f_ref, rtol=1e-12, atol=1e-12 * scale)
    touching = s_ref != 0
    # s0 + Δs cancels where the shear reverses: compare against the stretches' scale
    assert np.allclose(stick[touching], s_ref[touching], rtol=0, atol=1e-12 * abs(s_ref).max())
    assert np.allclose(power, p_ref, rtol=1e-9, atol=1e-12 * np.abs(p_ref).max())
    assert np.all(energy >= 0)
    # without ``advance`` the stored stretch is used and left as it is
    kept = stick.copy()
    _call(net, u, v, intact, stick, kt, mu, dt, False)
    assert np.array_equal(stick, kept)


def _pressed_crack():
    """One broken bond (i, slot 0 to j at +x; the tangent is +y) pressed to 0.02 l
    overlap, j sliding along it at 1 m/s."""
    net = _net(["lattice.length_m=10e-6", "lattice.width_m=6.9e-6", "grains.enabled=false"])
    i = int(np.flatnonzero(net.neighbour[:, 0] >= 0)[len(net.neighbour) // 2])
    j = int(net.neighbour[i, 0])  # slot 0: j lies at +x, the tangent is +y
    intact = net.intact0.copy()
    intact[i] &= np.uint8(0xFE)
    intact[j] &= np.uint8(~(1 << 3) & 0xFF)
    u, v = np.zeros((net.n, 2)), np.zeros((net.n, 2))
    u[j, 0] = -0.02 * net.spacing_m
    v[j, 1] = 1.0
    return net, i, j, intact, u, v


def test_a_closed_crack_sticks_then_slips_at_mu_f_n():
    """One broken bond pressed to 0.02 l overlap, its ends sheared at a steady 1 m/s:
    the tangential force grows as kt x the shear displacement, holds at μ f_n once it
    gets there, and from then on each step dissipates μ f_n x its slip. Opposite forces
    and equal stretches at the two ends."""
    net, i, j, intact, u, v = _pressed_crack()
    kt, mu, dt = 0.5 * net.contact_kn, 0.3, 1e-10  # the limit after 120 steps
    fn = net.contact_kn * 0.02 * net.spacing_m
    stick = np.zeros((net.n, 6))
    forces, slipped_power = [], []
    for step in range(1, 400):
        f, power, _, total = _call(net, u, v, intact, stick, kt, mu, dt, True)
        assert f[i] == pytest.approx(-f[j], rel=1e-12)
        assert stick[i, 0] == stick[j, 3]
        forces.append(f[i, 1])
        sticking = kt * step * 1.0 * dt < mu * fn
        if sticking:
            assert f[i, 1] == pytest.approx(kt * step * dt, rel=1e-9)
            assert total == pytest.approx(0.0, abs=1e-12 * mu * fn)
        else:
            slipped_power.append(total)
    assert np.max(forces) == pytest.approx(mu * fn, rel=1e-12)
    assert len(slipped_power) > 100
    assert np.median(slipped_power) == pytest.approx(mu * fn * 1.0, rel=1e-9)


def test_a_contact_that_opens_books_what_its_spring_held():
    """A stuck crack whose ends part: the stretch goes to 0 at both ends, and the step
    books as dissipation the stored ½ kt s₀² plus the step's work ½ kt s₀ Δs (the
    trapezoid with the force 0 at its end), so the energy balance does not lose it."""
    net, i, j, intact, u, v = _pressed_crack()
    kt, mu, dt = 0.5 * net.contact_kn, 0.3, 1e-10
    stick = np.zeros((net.n, 6))
    for _ in range(50):  # sticking: s0 = 50 x 1 m/s x dt
        _call(net, u, v, intact, stick, kt, mu, dt, True)
    s0 = stick[i, 0]
    assert s0 == pytest.approx(50 * dt, rel=1e-9)
    u[j, 0] = 0.01 * net.spacing_m  # apart
    f, _, energy, total = _call(net, u, v, intact, stick, kt, mu, dt, True)
    assert stick[i, 0] == 0.0 and stick[j, 3] == 0.0
    assert not f[i].any() and not energy[i]
    released = 0.5 * kt * s0 * (1.0 * dt) + 0.5 * kt * s0**2
    assert total == pytest.approx(released / dt, rel=1e-9)
    f, _, _, total = _call(net, u, v, intact, stick, kt, mu, dt, True)  # apart: nothing
    assert total == 0.0


def test_the_capped_law_leaves_the_stretches_out_of_the_checkpoint(tmp_path):
    for sets, carried in (([], False), ([SPRING], True)):
        through_checkpoint(Simulation(*_scene(sets)), tmp_path / "checkpoint.npz")
        with np.load(tmp_path / "checkpoint.npz") as z:
            assert ("stick" in z.files) == carried


def _scene(sets):
    cfg = load_config(None, [*STRIP, *sets])
    return build_sample(cfg)[0], cfg


def test_without_friction_it_is_the_capped_law_bit_for_bit():
    runs = []
    for law in ("capped", "spring"):
        cfg = load_config(
            None,
            [*STRIP, "voids.porosity=0.2", "voids.diameter_m=4e-6", "voids.tolerance=0.02",
             "loading.velocity_m_s=300", "contact.friction=0", f"contact.friction_law={law}"],
        )  # fmt: skip
        sim = Simulation(build_sample(cfg)[0], cfg)
        sim.advance(300)
        assert sim.diagnostics()["broken_bonds"] > 100
        runs.append(sim.state_sha256())
    assert runs[0] == runs[1]


@pytest.fixture(scope="module")
def dense_run():
    cfg = load_config(None, [*STRIP, "voids.porosity=0", "loading.velocity_m_s=300", SPRING])
    sim = Simulation(build_sample(cfg)[0], cfg)
    sim.advance(300)
    return sim


def test_a_fracturing_run_keeps_newton_and_the_energy_balance(dense_run):
    """A dense polycrystal at 300 m/s (no void-rim elements, so the seed law's own drift
    is absent): momentum = the piston's impulse to 1e-9, the two ends of every touching
    broken bond hold the same stretch, and no energy is created (fracture takes it out:
    unaccounted > 0; measured +0.0098 of the input, the capped law +0.0097)."""
    sim = dense_run
    d = sim.diagnostics()
    assert d["broken_bonds"] > 500
    assert sim.momentum_x() == pytest.approx(
        float(sim.state.accumulator("impulse_x_n_s")), rel=1e-9
    )
    net = sim.net
    i, k = np.nonzero(sim.state.stick)
    assert len(i) > 100
    assert np.array_equal(sim.state.stick[i, k], sim.state.stick[net.neighbour[i, k], (k + 3) % 6])
    put_in = d["work_done_j"] + d["initial_kinetic_energy_j"]
    assert 0 < d["unaccounted_energy_j"] < 0.05 * put_in


def test_a_resumed_run_carries_the_stretches(dense_run, tmp_path):
    cfg = dense_run.cfg
    first = Simulation(build_sample(cfg)[0], cfg)
    first.advance(200)
    saved = through_checkpoint(first, tmp_path / "checkpoint.npz")
    assert np.count_nonzero(saved.stick) > 0
    again = Simulation(build_sample(cfg)[0], cfg)
    again.restore(saved)
    first.advance(100, keep_pairs=True)
    again.advance(100, keep_pairs=True)
    assert again.state_sha256() == first.state_sha256()


@pytest.mark.parametrize("value", ["0", "1.5"])
def test_the_stiffness_ratio_outside_0_1_is_an_error(value):
    with pytest.raises(ConfigError, match="contact.tangential_stiffness_ratio"):
        load_config(None, [SPRING, f"contact.tangential_stiffness_ratio={value}"])

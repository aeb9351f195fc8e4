"""Physics of the rotational spring law (docs/model.md §3b), stated as tests: the static
moduli, the wave speeds and the Hugoniot stress of the continuum it is calibrated to;
momentum, angular momentum and energy through fracture; the stability bound."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_physics import V_P, column_profile, front_speed, piston_sim

from lsmshock import observables as obs
from lsmshock.config import load_config
from lsmshock.kernels import rotational as kr
from lsmshock.loading import wave_speeds
from lsmshock.sample import build_sample
from lsmshock.scenes import free_disc
from lsmshock.solver import Simulation
from lsmshock.state import State
from lsmshock.statics import max_frequency, uniaxial_tension

ROT = "model.law=rotational"
#: a second material, a soda-lime glass: E 70 GPa, G 28.7 GPa (ν = 0.22), ρ 2500 kg/m³
GLASS = [
    "material.youngs_modulus_pa=70e9",
    "material.shear_modulus_pa=28.7e9",
    "material.density_kg_m3=2500",
]
MATERIALS = {"model material": [], "glass": GLASS}


@pytest.mark.parametrize("material", MATERIALS)
@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_static_moduli_of_a_dense_strip(plane, material):
    """Uniaxial tension by reaction forces (statics.uniaxial_tension, the rotational
    Hessian): E and ν within 1 % of the config's (plane strain: E / (1 − ν²) and
    ν / (1 − ν)), particles free to turn."""
    cfg = load_config(
        None,
        ["lattice.length_m=60e-6", "lattice.width_m=30e-6", "grains.enabled=false",
         f"model.plane={plane}", ROT, *MATERIALS[material]],
    )  # fmt: skip
    r = uniaxial_tension(build_sample(cfg)[0], cfg, 1e-3)
    e, nu = cfg.material.youngs_modulus_pa, cfg.poisson_ratio
    e_exp, nu_exp = (e, nu) if plane == "stress" else (e / (1 - nu**2), nu / (1 - nu))
    assert r["youngs_modulus_pa"] == pytest.approx(e_exp, rel=0.01)
    assert r["poisson_ratio"] == pytest.approx(nu_exp, rel=0.01)


@pytest.mark.parametrize("material", MATERIALS)
@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_longitudinal_wave_speed_and_hugoniot_stress(plane, material):
    """A 10 m/s piston: the front runs at c_L and carries σ_xx = −ρ c_L v_p, each within
    1 % (the virial's symmetric part is the stress)."""
    sim, cfg = piston_sim(plane, ROT, *MATERIALS[material])
    c_l, _ = wave_speeds(cfg)
    steps = round(90e-6 / c_l / sim.dt_s)  # the front at 30 % and 60 % of the strip
    speed, x2 = front_speed(sim, 0, (steps, steps))
    assert speed == pytest.approx(c_l, rel=0.01)
    x, sxx = column_profile(sim, sim.stress()[:, 0])
    plateau = (x > 0.2 * x2) & (x < 0.7 * x2)
    rho = cfg.material.density_kg_m3
    assert np.mean(sxx[plateau]) == pytest.approx(-rho * c_l * V_P, rel=0.01)


@pytest.mark.parametrize("material", MATERIALS)
def test_shear_wave_speed(material):
    """A transverse piston: the shear front runs at c_T = √(G / ρ) within 1 %."""
    sim, cfg = piston_sim("stress", ROT, *MATERIALS[material])
    sim.drive.set_velocity([0.0, V_P])
    _, c_t = wave_speeds(cfg)
    steps = round(90e-6 / c_t / sim.dt_s)
    speed, _ = front_speed(sim, 1, (steps, steps))
    assert speed == pytest.approx(c_t, rel=0.01)


def test_the_stability_bound_is_below_the_true_limit():
    """The Gershgorin bound of the rotational law (network.stable_dt) is below 2 / ω_max,
    ω_max the largest frequency of a dense periodic patch with its spin modes (mass-
    weighted Hessian), and not far below it (the bound is what dt_safety scales)."""
    cfg = load_config(
        None, ["lattice.length_m=12e-6", "lattice.width_m=12e-6", "grains.enabled=false", ROT]
    )
    sim = Simulation(build_sample(cfg)[0], cfg)
    exact = 2.0 / max_frequency(sim.net)
    assert 0.5 * exact < sim.dt_bound_s <= exact


def shattering_disc(dt_factor: float = 1.0, *sets: str):
    """A free dense disc (radius 9 µm, ~290 particles) flying apart: an expansion, a spin
    and random velocities that break most of its bonds within ~50 steps (friction off
    unless ``sets`` say)."""
    cfg = load_config(
        None,
        ["lattice.length_m=24e-6", "lattice.width_m=22e-6", "grains.enabled=false",
         "voids.porosity=0", "loading.kind=flyer", ROT, "contact.friction=0", *sets],
    )  # fmt: skip
    sample = free_disc(build_sample(cfg)[0], 9e-6)
    base = Simulation(sample, cfg)
    sim = Simulation(sample, cfg, dt_s=base.dt_s * dt_factor)
    x = sim.net.reference_m
    c = x.mean(axis=0)
    rng = np.random.default_rng(11)
    v = 2.0e7 * (x - c) + 1.0e7 * np.stack([-(x - c)[:, 1], (x - c)[:, 0]], axis=1)
    sim.state.v[:] = v + rng.normal(0, 20.0, v.shape)
    return sim


def ledger(sim) -> dict:
    o = sim.observed()
    keep = sim.drive.not_driven
    return {
        "p": sim.net.mass_kg * sim.state.v.sum(axis=0),
        "L": obs.angular_momentum(sim.net, sim.state, keep),
        "E": o.kinetic_j + o.elastic_j + o.fracture_j + o.dissipated_j,
        "broken": o.broken[0],
    }


@pytest.mark.parametrize(
    "friction",
    [["contact.friction=0"], ["contact.friction=0.3"],
     ["contact.friction=0.3", 'contact.friction_law="spring"']],
    ids=["no friction", "capped friction", "spring friction"],
)  # fmt: skip
def test_a_shattering_free_disc_conserves_momentum_and_angular_momentum(friction):
    """1e4 steps of a disc that breaks most of its bonds, with contact and without or
    with either friction law (whose torques turn the particles): linear momentum to
    1e-12 of m Σ|v| and angular momentum (orbital + spin about the origin) to 1e-10 of
    m Σ|x||v|."""
    sim = shattering_disc(1.0, *friction)
    start = ledger(sim)
    x, v = sim.net.reference_m, sim.state.v
    p_scale = sim.net.mass_kg * np.abs(v).sum()
    l_scale = sim.net.mass_kg * float(np.sum(np.hypot(*x.T) * np.hypot(*v.T)))
    sim.advance(10_000)
    end = ledger(sim)
    assert end["broken"] > 0.5 * sim.net.n_bonds
    assert np.abs(end["p"] - start["p"]).max() < 1e-12 * p_scale
    assert abs(end["L"] - start["L"]) < 1e-10 * l_scale
    assert np.abs(sim.state.theta).max() > 0.1  # the fragments do turn


@pytest.mark.parametrize(
    "friction", [["contact.friction=0"], ["contact.friction=0.3"]],
    ids=["no friction", "capped friction"],
)  # fmt: skip
def test_the_energy_error_is_second_order_in_the_step(friction, capsys):
    """The same shattering disc over the same 2000 Δt at Δt, Δt / 2 and Δt / 4 (Δt the
    config's, 0.2 x the bound): the energy ledger (kinetic with spin + elastic + contact +
    fracture + friction) closes, and its error falls by 4 when the step halves, at both
    pairs: 3 < ratio < 5.5.

    The error measured is the largest |E(t) − E(0)| / E(0) over the run, read at the same
    100 times at each step. Velocity Verlet conserves a shadow energy within O(Δt²) of E,
    so |E(t) − E(0)| is Δt² times a function of the state; its largest value is set where
    the disc shatters (the first 20 Δt, the same with and without friction) and falls by
    3.97, 3.97 at both pairs (3.99, 4.02 on to Δt / 16). The error at the last time is
    not a fair measure: it is the same Δt² factor read at a state that differs with the
    step (which bonds break at which step, a chaotic sequence), so its ratio scatters,
    2.82, 4.17, 6.63, 4.92 from Δt to Δt / 16 without friction, 6.07, 8.18 with (printed).
    Past the shatter (t >= 100 Δt) the largest error falls by 4.07, 4.00 (no friction) and
    4.05, 4.17 (capped friction), which is asserted too, so the contacts' and the friction's
    part of the ledger is held to second order as well. The band 3-5.5 is about Verlet's
    4: a first-order error (2) or a third-order one (8) falls outside it, the measured
    factors (3.97-4.17) well inside; the last-time ratios would fail it."""
    every, samples = 20, 100
    peak, late, last = [], [], []
    for halvings in range(3):
        n = 2**halvings
        sim = shattering_disc(1.0 / n, *friction)
        e0 = ledger(sim)["E"]
        errors = []
        for _ in range(samples):
            sim.advance(every * n)
            errors.append(abs(ledger(sim)["E"] - e0) / e0)
        peak.append(max(errors))
        late.append(max(errors[5:]))  # t >= 100 Δt: after the shatter
        last.append(errors[-1])
    factors = {
        name: [e[k] / e[k + 1] for k in range(2)]
        for name, e in (("largest", peak), ("after the shatter", late), ("last", last))
    }
    with capsys.disabled():
        print(f"\n  largest energy error at Δt, Δt/2, Δt/4: {[f'{e:.3g}' for e in peak]}")
        for name, f in factors.items():
            print(f"  factor when Δt halves ({name}): {[f'{x:.2f}' for x in f]}")
    assert peak[0] < 1e-3  # measured 8.8e-5
    for name in ("largest", "after the shatter"):
        assert all(3.0 < f < 5.5 for f in factors[name]), (name, factors[name])


def test_a_compressed_bond_hands_its_compression_to_the_contact(capsys):
    """Contact at a break (docs/model.md §4e, §5b): one bond of a disc at rest, compressed
    by 2 % of l and sheared by turning one end 0.02 rad, is the only one that can break
    (U_s 1e-13 J, the others 1 J). One step breaks it; the contact of the broken pair
    takes its compression over, ½ kn (l − r)² to round-off (the contact's zero force at
    r = l), and the ledger (kinetic + elastic + contact + fracture) is the same before and
    after but for the step's integration error: measured 5.3e-3 and 1.7e-4 of ½ kn δn² at
    Δt and Δt / 4, against 2.8e-3 and 1.1e-5 with the bond held, so the break's own share,
    2.5e-3 and 1.5e-4, falls as Δt² (the booking of §4e). Without the handover the ledger
    would jump by the whole ½ kn δn²."""
    cfg = load_config(
        None,
        ["lattice.length_m=16e-6", "lattice.width_m=14e-6", "grains.enabled=false",
         "voids.porosity=0", "loading.kind=flyer", ROT, "contact.friction=0"],
    )  # fmt: skip
    disc = free_disc(build_sample(cfg)[0], 5e-6)
    x = disc.position_m
    i = int(np.argmin(np.hypot(*(x - x.mean(axis=0)).T)))
    b = int(np.flatnonzero(disc.bonds[:, 0] == i)[0])
    j = int(disc.bonds[b, 1])
    threshold = np.where(np.arange(len(disc.bonds)) == b, 1e-13, 1.0)
    disc = dataclasses.replace(disc, bond_threshold_j=threshold)
    dt = Simulation(disc, cfg).dt_s
    for factor, at_most in ((1.0, 1e-2), (0.25, 1e-3)):
        sim = Simulation(disc, cfg, dt_s=factor * dt)
        net, st = sim.net, sim.state
        l = net.spacing_m
        st.u[j] = -0.02 * (x[j] - x[i]) / np.hypot(*(x[j] - x[i])) * l
        st.theta[i] = 0.02
        # the forces of that state (the bond holds in this pass): Verlet's first half kick
        p = State.at_rest(net, st.u, st.intact, st.theta).particles
        no_break = net.record._replace(thr2=np.full((1, 1), np.inf), uniform_thr=True)
        kr.rotational_forces(p, no_break, net.spring_law, 0.0)
        st.f[:], st.moment[:] = p.f, p.moment
        before = ledger(sim)
        sim.advance(1)
        after = ledger(sim)
        assert (before["broken"], after["broken"]) == (0, 1)
        r = np.hypot(*(sim.positions()[j] - sim.positions()[i]))
        compression = 0.5 * net.rot_kn * (l - r) ** 2
        assert st.slot_energy.sum() == pytest.approx(compression, rel=1e-9)
        jump = (after["E"] - before["E"]) / compression
        with capsys.disabled():
            print(f"\n  Δt x {factor}: ledger change {jump:.2e} of ½ kn δn²")
        assert abs(jump) < at_most


def spinning_disc(law: str, omega: float, turn_rad: float) -> tuple[float, float, int]:
    """A free intact disc (radius 9 µm) set spinning rigidly at ``omega`` (its particles
    turning with it under the rotational law), stepped until it turned ``turn_rad``:
    (elastic energy / initial kinetic energy, largest over the run, broken bonds)."""
    cfg = load_config(
        None,
        ["lattice.length_m=24e-6", "lattice.width_m=22e-6", "grains.enabled=false",
         "voids.porosity=0", "loading.kind=flyer", f"model.law={law}"],
    )  # fmt: skip
    sim = Simulation(free_disc(build_sample(cfg)[0], 9e-6), cfg)
    x = sim.net.reference_m
    c = x.mean(axis=0)
    sim.state.v[:] = omega * np.stack([-(x - c)[:, 1], (x - c)[:, 0]], axis=1)
    if law == "rotational":
        sim.state.omega[:] = omega
    ke0 = sim.kinetic_energy()
    chunks = 20
    steps = math.ceil(turn_rad / omega / sim.dt_s / chunks)
    worst = 0.0
    for _ in range(chunks):
        sim.advance(steps)
        worst = max(worst, sim.elastic_energy() / ke0)
    return worst, sim.broken_counts()[0]


@pytest.mark.slow
def test_a_spinning_disc_keeps_its_shape(capsys):
    """Objectivity in motion: an intact disc spinning at 8e6 rad/s (edge speed 72 m/s,
    centrifugal strain ρ ω² R² / E ~ 1e-4) turned by 2.5 rad stores at most 1e-3 of its
    kinetic energy and breaks nothing; the seed law, which sees the turn as strain (u =
    (R − I) x, a linear strain of cos θ − 1 ~ −0.9 at the end), is printed beside it."""
    worst, broken = spinning_disc("rotational", 8e6, 2.5)
    seed_worst, seed_broken = spinning_disc("seed", 8e6, 2.5)
    with capsys.disabled():
        print(
            f"\n  spinning disc, 2.5 rad: elastic / kinetic at most {worst:.1e} "
            f"(rotational, {broken} broken), {seed_worst:.2g} (seed, {seed_broken} broken)"
        )
    assert broken == 0
    assert worst < 1e-3


def homogeneous(kind: str, strain: float):
    """A dense patch under a homogeneous uniaxial strain (u_x = ε x) or simple shear
    (u_x = γ y, particles turned by the continuum's rotation −γ/2): (mean per-particle
    stress (xx, yy, xy) of the particles whose bonds all stay inside the patch, the
    largest deviation from the mean, λ, μ)."""
    cfg = load_config(
        None, ["lattice.length_m=30e-6", "lattice.width_m=24e-6", "grains.enabled=false", ROT]
    )
    sim = Simulation(build_sample(cfg)[0], cfg)
    x0 = sim.net.reference_m
    if kind == "uniaxial":
        sim.state.u[:, 0] = strain * x0[:, 0]
    else:
        sim.state.u[:, 0] = strain * x0[:, 1]
        sim.state.theta[:] = -0.5 * strain
    l, w = sim.net.spacing_m, sim.net.width_m
    inner = (np.abs(x0[:, 1] - w / 2) < w / 2 - 2 * l) & (x0[:, 0] > 4 * l)
    inner &= x0[:, 0] < x0[:, 0].max() - 4 * l
    s = sim.stress()[inner]
    from lsmshock.springs import lame

    lam, mu = lame(cfg.material.youngs_modulus_pa, cfg.material.shear_modulus_pa, "stress")
    return s.mean(axis=0), np.abs(s - s.mean(axis=0)).max(axis=0), lam, mu


@pytest.mark.parametrize("kind", ["uniaxial", "shear"])
def test_the_stress_is_the_continuums_under_homogeneous_strain(kind, capsys):
    """The symmetric bond virial (observables.stress) per particle: at a strain of 1e-5,
    uniaxial σ = ((λ + 2μ) ε, λ ε, 0) and simple shear σ = (0, 0, μ γ), every interior
    particle within 0.5 % of the continuum (of its largest component). At 2 % strain the
    law's geometric nonlinearity (|r| − l, the current bond vector in the virial) moves
    the stress off the linear continuum; printed, not asserted."""
    for strain in (1e-5, 0.02):
        mean, spread, lam, mu = homogeneous(kind, strain)
        if kind == "uniaxial":
            expected = np.array([(lam + 2 * mu) * strain, lam * strain, 0.0])
        else:
            expected = np.array([0.0, 0.0, mu * strain])
        scale = np.abs(expected).max()
        worst = (np.abs(mean - expected) + spread).max() / scale
        with capsys.disabled():
            print(f"\n  {kind} {strain:g}: per-particle stress off the continuum by {worst:.2e}")
        if strain < 1e-3:
            assert worst < 5e-3


@pytest.mark.parametrize(
    "law,weight,onset_gpa",
    [("seed", 0.25, 9.88), ("rotational", 0.25, 9.88), ("rotational", 1.0, 4.94)],
)
def test_break_onset_under_uniaxial_compression(law, weight, onset_gpa, capsys):
    """docs/model.md §4: under uniaxial strain the ±60° bonds take δs = (√3/4) l ε and the
    compressed normal energy does not count, so the first bonds break at
    ε_c = (4 / (√3 l)) √(2 U_s / k), σ_c = (λ + 2μ) ε_c, with k the shear stiffness the
    criterion weighs: the seed law's ks, 9.9 GPa at G_c = 4 J/m² (U_s = 2e-12 J); for
    the rotational law w ks (``model.break_shear_weight``): at the default w = 1/4,
    ks / 4 = ks_seed and the same 9.9 GPa (the calibration: one U_s, one material); at
    w = 1 half of it, 4.9 GPa. Checked with each law's own kernel on a dense periodic
    lattice compressed homogeneously: no interior bond breaks at 0.99 ε_c, only inclined
    ones at 1.01 ε_c."""
    from lsmshock.kernels.bonds import bond_forces
    from lsmshock.kernels.rotational import rotational_forces
    from lsmshock.springs import interior_constants, lame, rotational_constants

    cfg = load_config(
        None,
        ["lattice.length_m=20e-6", "lattice.width_m=12e-6", "grains.enabled=false",
         "voids.porosity=0", f"model.law={law}", f"model.break_shear_weight={weight}"],
    )  # fmt: skip
    sim = Simulation(build_sample(cfg)[0], cfg)
    net, m = sim.net, cfg.material
    l, t = net.spacing_m, net.thickness_m
    u_s = cfg.fracture.grain_energy_j_m2 * l * t / 2
    consts = rotational_constants if law == "rotational" else interior_constants
    ks = consts(m.youngs_modulus_pa, m.shear_modulus_pa, t, "stress")[1]
    if law == "rotational":
        ks *= weight
        assert net.spring_law.ks_break == pytest.approx(ks, rel=1e-15)
    eps_c = 4 / (math.sqrt(3) * l) * math.sqrt(2 * u_s / ks)
    lam, mu = lame(m.youngs_modulus_pa, m.shear_modulus_pa, "stress")
    sigma_c = (lam + 2 * mu) * eps_c
    interior = net.tri_mask == 3  # whole-triangle slots (the seed law's surface differs)
    broken = {}
    for factor in (0.99, 1.01):
        p = sim.state.particles._replace(
            u=np.stack([-factor * eps_c * net.reference_m[:, 0], np.zeros(net.n)], axis=1),
            intact=net.intact0.copy(), f=np.zeros((net.n, 2)),
        )  # fmt: skip
        if law == "rotational":
            p = p._replace(moment=np.zeros(net.n), fracture=np.zeros(net.n))
            rotational_forces(p, net.record, net.spring_law, 0.0)
        else:
            bond_forces(p, net.record)
        lost = ((net.intact0 & ~p.intact)[:, None] >> np.arange(6, dtype=np.uint8)) & 1
        broken[factor] = lost.astype(bool) & interior
    with capsys.disabled():
        print(f"\n  {law}: break onset under uniaxial compression {sigma_c / 1e9:.2f} GPa")
    assert sigma_c / 1e9 == pytest.approx(onset_gpa, rel=2e-3)
    assert not broken[0.99].any()
    _, k = np.nonzero(broken[1.01])
    assert len(k) > 0 and not np.isin(k, [0, 3]).any()  # the inclined bonds, not the x ones

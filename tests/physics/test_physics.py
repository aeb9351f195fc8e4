"""Physics of the solver, stated as tests: wave speeds, Hugoniot stress, energy,
momentum, the fracture criterion, the static modulus (docs/model.md §3, §4, §6, §7, §9)."""

from __future__ import annotations

import numpy as np
import pytest

from lsmshock.config import load_config
from lsmshock.kernels.bonds import bond_forces
from lsmshock.kernels.records import Bonds, Particles
from lsmshock.loading import wave_speeds
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation, TimeStepTooLarge
from lsmshock.springs import block_table, bond_frame_constants, directions, lame
from lsmshock.statics import uniaxial_tension

V_P = 10.0  # m/s: elastic, far below any break


def piston_sim(plane="stress", *extra):
    cfg = load_config(
        None,
        [
            "lattice.length_m=300e-6",
            "lattice.width_m=5.2e-6",
            "grains.enabled=false",
            f"model.plane={plane}",
            f"loading.velocity_m_s={V_P}",
            *extra,
        ],
    )
    return Simulation(build_sample(cfg)[0], cfg), cfg


def column_profile(sim, values):
    """Mean of ``values`` per lattice column, with the column's mean x."""
    col = sim.sample.lattice_col
    count = np.bincount(col)
    x = np.bincount(col, sim.net.reference_m[:, 0]) / np.maximum(count, 1)
    return x[count > 0], (np.bincount(col, values) / np.maximum(count, 1))[count > 0]


def front(x, v, level):
    """x where ``v`` first falls below ``level`` coming from the driven end (interpolated)."""
    k = int(np.argmax(v < level))
    return x[k - 1] + (level - v[k - 1]) * (x[k] - x[k - 1]) / (v[k] - v[k - 1])


def front_speed(sim, component: int, steps: tuple[int, int]) -> tuple[float, float]:
    """Speed of the half-amplitude point of v[:, component] between two times, and the
    front's last position."""
    fronts = []
    for n in steps:
        sim.advance(n)
        x, vc = column_profile(sim, sim.state.v[:, component])
        fronts.append((sim.time_s, front(x, vc, V_P / 2)))
    (t1, x1), (t2, x2) = fronts
    return (x2 - x1) / (t2 - t1), x2


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_elastic_piston_front_speed_and_hugoniot_stress(plane):
    sim, cfg = piston_sim(plane)
    c_l, _ = wave_speeds(cfg)
    speed, x2 = front_speed(sim, 0, (600, 1200))
    assert speed == pytest.approx(c_l, rel=0.02)
    x, sxx = column_profile(sim, sim.stress()[:, 0])
    plateau = (x > 0.2 * x2) & (x < 0.7 * x2)
    rho = cfg.material.density_kg_m3
    assert np.mean(sxx[plateau]) == pytest.approx(-rho * c_l * V_P, rel=0.02)


def test_shear_wave_speed():
    sim, cfg = piston_sim()
    sim.drive.set_velocity([0.0, V_P])
    _, c_t = wave_speeds(cfg)
    speed, _ = front_speed(sim, 1, (900, 1800))
    assert speed == pytest.approx(c_t, rel=0.02)
    g = cfg.material.density_kg_m3 * speed**2
    assert g == pytest.approx(cfg.material.shear_modulus_pa, rel=0.04)


def test_elastic_energy_balance_and_momentum():
    """The piston's work is the kinetic + elastic energy to Verlet's shadow-energy offset:
    measured (KE + elastic) / work − 1 = 2.2e-5, 1.1e-5, 7.4e-6, 5.5e-6 at steps 400-1600
    (dt 0.2 x the bound; asserted below 1e-4), and the momentum is the piston's impulse to
    rounding (measured 3e-15; asserted 1e-12)."""
    sim, _ = piston_sim()
    for _ in range(4):
        sim.advance(400)
        d = sim.diagnostics()
        work = d["work_done_j"]
        assert work > 0
        assert d["kinetic_energy_j"] + d["elastic_energy_j"] == pytest.approx(work, rel=1e-4)
        assert d["momentum_x_kg_m_s"] == pytest.approx(
            sim.state.accumulator("impulse_x_n_s"), rel=1e-12
        )


def two_particle_network():
    """Particles 0 and 1 joined along x by an interior (two-triangle) bond."""
    table = block_table(250e9, 104e9, 1e-6, "stress")
    nbr = np.full((2, 6), -1, np.int32)
    nbr[0, 0], nbr[1, 3] = 1, 0
    tri = np.full((2, 6), 3, np.uint8)
    return nbr, tri, table, bond_frame_constants(table)


def step_bond(u, intact, thr):
    nbr, tri, table, knks = two_particle_network()
    f = np.zeros((2, 2))
    bonds = Bonds(
        x0=np.array([[0.0, 0.0], [1e-6, 0.0]]), nbr=nbr, tri=tri, intact0=intact.copy(),
        thr2=np.full((1, 1), 2 * thr), uniform_thr=True, blocks=table, knks=knks,
        dirs=directions(), mass=1.0, spacing=1e-6, width=1.0,
    )  # fmt: skip
    bond_forces(Particles(u=u, v=np.zeros_like(u), f=f, intact=intact), bonds)
    return f


@pytest.mark.parametrize("side", [-1, 1])
def test_bond_breaks_exactly_at_its_threshold(side):
    _, _, _, knks = two_particle_network()
    kn = knks[0, 3, 0]
    thr = 5e-12
    stretch = np.sqrt(2 * thr / kn) * (1 + side * 1e-9)
    intact = np.array([1, 8], np.uint8)
    f = step_bond(np.array([[0.0, 0.0], [stretch, 0.0]]), intact, thr)
    if side < 0:
        assert intact.tolist() == [1, 8] and f[0, 0] > 0
    else:
        assert intact.tolist() == [0, 0] and np.all(f == 0)


def test_shear_energy_counts_compression_does_not():
    _, _, _, knks = two_particle_network()
    ks = knks[0, 3, 1]
    intact = np.array([1, 8], np.uint8)
    step_bond(np.array([[0.0, 0.0], [-1e-7, 0.0]]), intact, 5e-12)  # 10 % compression
    assert intact.tolist() == [1, 8]
    slide = np.sqrt(2 * 5e-12 / ks) * 1.001
    step_bond(np.array([[0.0, 0.0], [-1e-7, slide]]), intact, 5e-12)
    assert intact.tolist() == [0, 0]


def test_a_broken_bond_never_heals():
    intact = np.array([1, 8], np.uint8)
    step_bond(np.array([[0.0, 0.0], [1e-7, 0.0]]), intact, 5e-12)
    assert intact.tolist() == [0, 0]
    f = step_bond(np.zeros((2, 2)), intact, 5e-12)
    f = step_bond(np.array([[0.0, 0.0], [1e-9, 0.0]]), intact, 5e-12)
    assert intact.tolist() == [0, 0] and np.all(f == 0)


@pytest.mark.parametrize("plane", ["stress", "strain"])
@pytest.mark.parametrize("strain", [1e-3, -1e-3])
def test_static_youngs_modulus_in_tension_and_compression(plane, strain):
    """Quasi-static uniaxial stress (source §2.3): E within 1 % of the preset; in plane
    strain the in-plane test gives E / (1 − ν²) and ν / (1 − ν)."""
    cfg = load_config(
        None,
        [
            "lattice.length_m=60e-6",
            "lattice.width_m=30e-6",
            "grains.enabled=false",
            f"model.plane={plane}",
        ],
    )
    r = uniaxial_tension(build_sample(cfg)[0], cfg, strain)
    nu = cfg.poisson_ratio
    e_exp, nu_exp = (250e9, nu) if plane == "stress" else (250e9 / (1 - nu**2), nu / (1 - nu))
    assert r["youngs_modulus_pa"] == pytest.approx(e_exp, rel=0.01)
    assert r["poisson_ratio"] == pytest.approx(nu_exp, rel=0.01)
    assert np.sign(r["reaction_n"]) == np.sign(strain)


def test_stress_of_the_seed_network_under_uniaxial_strain():
    """The seed law's stress (observables.stress: the element stress of the intact
    triangles, element_stress.py) is the FE stress, σ = ((λ + 2μ) ε, λ ε, 0), averaged
    over the strip including its end columns; the bond virial alone gave σ_yy = (λ + μ)/2
    ε (tests/physics/test_stress.py). Pinned here so a change of the stress measure is
    seen."""
    cfg = load_config(
        None, ["lattice.length_m=40e-6", "lattice.width_m=20e-6", "grains.enabled=false"]
    )
    sim = Simulation(build_sample(cfg)[0], cfg)
    eps = 1e-3
    sim.state.u[:, 0] = eps * sim.net.reference_m[:, 0]
    x = sim.net.reference_m[:, 0]
    s = sim.stress()[(x > 5e-6) & (x < 35e-6)].mean(axis=0)
    lam, mu = lame(250e9, 104e9, "stress")
    assert s[0] == pytest.approx((lam + 2 * mu) * eps, rel=2e-3)
    assert s[1] == pytest.approx(lam * eps, rel=2e-3)
    assert abs(s[2]) < 1e-9 * abs(s[0])


def test_requested_dt_above_the_bound_is_refused():
    cfg = load_config(None, ["lattice.length_m=20e-6", "lattice.width_m=10e-6", "run.dt_s=1e-10"])
    with pytest.raises(TimeStepTooLarge, match="stability bound"):
        Simulation(build_sample(cfg)[0], cfg)


def test_dt_beyond_the_true_limit_is_caught_as_blowup():
    at_bound, _ = piston_sim()
    # past omega_max dt = 2 (docs/model.md §7: ~120 ps)
    sim = Simulation(at_bound.sample, at_bound.cfg, dt_s=2.0 * at_bound.dt_bound_s)
    for _ in range(40):
        sim.advance(10)
        ok, why = sim.healthy()
        if not ok:
            break
    assert not ok and why and sim.step < 400

"""Break onset at a high-angle grain boundary (docs/model.md §4): the stress that carries
the calibration argument of configs/pzt_9p3.toml, 4.9 GPa at G_c^GB = 1 J/m² (where a
grain bond needs 9.9 GPa, tests/physics/test_rotational_law.py
::test_break_onset_under_uniaxial_compression).

Under uniaxial strain ε along x the ±60° bonds take δs = (√3/4) l ε and the compressed
normal energy does not count, so a bond of threshold U_s breaks from ε_c = (4 / (√3 l))
√(2 U_s / k), σ_c = (λ + 2μ) ε_c, k the shear stiffness the criterion weighs (the seed
law's ks; w ks under the rotational law, w = 1/4 by default = ks_seed / ks). A
high-angle GB bond has U_s^HAGB = G_c^GB l t / 2, a quarter of a grain bond's at 1 vs
4 J/m², so its onset is half the grain's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lsmshock.config import load_config
from lsmshock.kernels.bonds import bond_forces
from lsmshock.kernels.rotational import rotational_forces
from lsmshock.sample import build_sample
from lsmshock.sample.grains import BOND_GRAIN, BOND_HIGH_ANGLE_GB, BOND_LOW_ANGLE_GB
from lsmshock.solver import Simulation
from lsmshock.springs import interior_constants, lame, rotational_constants

#: a dense 20 x 12 um strip of two grains (round(area / size²) = 2 Voronoi seeds), GB
#: 1 J/m² and grains 4 J/m² as in pzt_9p3
BICRYSTAL = [
    "lattice.length_m=20e-6",
    "lattice.width_m=12e-6",
    "grains.size_m=11e-6",
    "voids.porosity=0",
    "fracture.grain_energy_j_m2=4",
    "fracture.gb_energy_j_m2=1",
]


def high_angle_bicrystal(law: str) -> Simulation:
    """The first seed whose two grains meet at a high-angle boundary (the orientations
    are random; the search is deterministic)."""
    for seed in range(100):
        cfg = load_config(None, [*BICRYSTAL, f"seed={seed}", f"model.law={law}"])
        sample = build_sample(cfg)[0]
        if sample.n_grains == 2 and np.any(sample.bond_class == BOND_HIGH_ANGLE_GB):
            return Simulation(sample, cfg)
    raise AssertionError("no two-grain high-angle sample in 100 seeds")


def broken_under(sim: Simulation, strain: float) -> np.ndarray:
    """(n, 6) slots that break when the whole lattice is compressed homogeneously by
    ``strain`` along x (u = −ε x, no lateral strain), with the law's own kernel."""
    net = sim.net
    p = sim.state.particles._replace(
        u=np.stack([-strain * net.reference_m[:, 0], np.zeros(net.n)], axis=1),
        intact=net.intact0.copy(),
        f=np.zeros((net.n, 2)),
    )
    if net.rotational:
        p = p._replace(moment=np.zeros(net.n), fracture=np.zeros(net.n))
        rotational_forces(p, net.record, net.spring_law, 0.0)
    else:
        bond_forces(p, net.record)
    lost = ((net.intact0 & ~p.intact)[:, None] >> np.arange(6, dtype=np.uint8)) & 1
    return lost.astype(bool)


@pytest.mark.parametrize("law", ["seed", "rotational"])
def test_a_high_angle_grain_boundary_starts_breaking_at_4p9_gpa(law):
    """A bicrystal compressed to 0.99 σ_c^GB breaks no bond; at 1.01 σ_c^GB its inclined
    high-angle GB bonds break, and no grain bond (they hold to 2 σ_c^GB)."""
    sim = high_angle_bicrystal(law)
    net, cfg, sample = sim.net, sim.cfg, sim.sample
    m, l, t = cfg.material, net.spacing_m, net.thickness_m
    cls = sample.bond_class
    assert not np.any(cls == BOND_LOW_ANGLE_GB) and np.sum(cls == BOND_HIGH_ANGLE_GB) > 20
    u_gb = cfg.fracture.gb_energy_j_m2 * l * t / 2
    # U_s − (U_s − U_s^HAGB) x 1, to rounding
    assert np.allclose(sample.bond_threshold_j[cls == BOND_HIGH_ANGLE_GB], u_gb, rtol=1e-12)
    consts = rotational_constants if law == "rotational" else interior_constants
    ks = consts(m.youngs_modulus_pa, m.shear_modulus_pa, t, "stress")[1]
    if law == "rotational":
        ks *= cfg.model.break_shear_weight
    eps_c = 4 / (math.sqrt(3) * l) * math.sqrt(2 * u_gb / ks)
    lam, mu = lame(m.youngs_modulus_pa, m.shear_modulus_pa, "stress")
    assert (lam + 2 * mu) * eps_c / 1e9 == pytest.approx(4.94, rel=2e-3)

    # each slot's bond class, through the network's bond ids
    slot_class = np.where(net.bond_id >= 0, cls[np.maximum(net.bond_id, 0)], 255)
    interior = net.tri_mask == 3  # whole-triangle slots (the seed law's surface differs)
    below = broken_under(sim, 0.99 * eps_c)
    assert not below.any(), f"{below.sum() // 2} bonds broke below the onset"
    above = broken_under(sim, 1.01 * eps_c) & interior
    _, k = np.nonzero(above)
    assert len(k) > 0 and not np.isin(k, [0, 3]).any()  # inclined bonds, not the x ones
    assert np.all(slot_class[above] == BOND_HIGH_ANGLE_GB)
    # every inclined interior high-angle GB bond goes at once (they all take the same δs)
    inclined = np.isin(np.arange(6), [1, 2, 4, 5])[None, :] & interior
    assert np.array_equal(above, inclined & (slot_class == BOND_HIGH_ANGLE_GB))
    # a grain bond (4x the threshold) holds to twice the strain: measured 2.000 ε_c (seed),
    # 1.981 ε_c (rotational: its bond geometry is not linear in ε, at 3.8 % strain the
    # shear angle runs ahead; at the GB's 1.9 % the onset is 0.995 ε_c)
    grain = interior & (slot_class == BOND_GRAIN)
    assert not (broken_under(sim, 1.97 * eps_c) & grain).any()
    assert (broken_under(sim, 2.01 * eps_c) & grain).any()

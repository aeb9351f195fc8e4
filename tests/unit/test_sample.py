"""Microstructure: lattice geometry, periodic wrap, voids, grains, thresholds, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import small_config, small_sample

from lsmshock.config import load_config
from lsmshock.sample import PorosityUnreachable, build_sample
from lsmshock.sample.grains import (
    BOND_GRAIN,
    BOND_HIGH_ANGLE_GB,
    BOND_LOW_ANGLE_GB,
    misorientation_deg,
    read_shockley,
)
from lsmshock.sample.lattice import REGION_FLYER, REGION_PISTON, REGION_SAMPLE, REGION_TRAP


def bond_vectors(s):
    """Minimum-image bond vectors x_j - x_i (periodic in y)."""
    d = s.position_m[s.bonds[:, 1]] - s.position_m[s.bonds[:, 0]]
    d[:, 1] -= s.width_m * np.round(d[:, 1] / s.width_m)
    return d


def degree(s):
    return np.bincount(s.bonds.ravel(), minlength=s.n_particles)


def dense(*extra):
    return build_sample(
        load_config(
            None,
            ["lattice.length_m=30e-6", "lattice.width_m=20e-6", "grains.enabled=false", *extra],
        )
    )[0]


def test_every_bond_has_length_l_and_a_lattice_direction():
    s = dense()
    d = bond_vectors(s)
    assert np.allclose(np.hypot(d[:, 0], d[:, 1]), s.spacing_m, rtol=1e-12, atol=0)
    angle = np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 180
    assert np.all(np.isclose(angle[:, None], [0, 60, 120], atol=1e-9).any(axis=1))


def test_interior_particles_have_six_neighbours_including_wrapped_rows():
    s = dense()
    deg = degree(s)
    x = s.position_m[:, 0]
    interior = (x > x.min() + 1.5 * s.spacing_m) & (x < x.max() - 1.5 * s.spacing_m)
    assert np.all(deg[interior] == 6)
    # the first and last rows are interior too: the top/bottom wrap is bonded
    edge_rows = interior & ((s.lattice_row == 0) | (s.lattice_row == s.n_rows - 1))
    assert edge_rows.sum() > 0 and np.all(deg[edge_rows] == 6)


def test_bonds_are_unique_and_ordered():
    s = dense()
    assert np.all(s.bonds[:, 0] < s.bonds[:, 1])
    key = s.bonds[:, 0].astype(np.int64) * s.n_particles + s.bonds[:, 1]
    assert len(np.unique(key)) == len(key)


def test_rows_even_and_width_rounded():
    s = dense("lattice.width_m=21e-6")
    assert s.n_rows % 2 == 0
    assert math.isclose(s.width_m, s.n_rows * s.spacing_m * math.sqrt(3) / 2)
    assert abs(s.width_m - 21e-6) <= s.spacing_m * math.sqrt(3) / 2


def test_smallest_lattice_has_no_duplicate_bonds():
    s = dense("lattice.length_m=4e-6", "lattice.width_m=3.4e-6")
    assert s.n_rows == 4
    key = s.bonds[:, 0].astype(np.int64) * s.n_particles + s.bonds[:, 1]
    assert len(np.unique(key)) == len(key)


def test_regions_flyer_sample_trap_unbonded_piston_bonded():
    s = dense(
        "loading.kind=flyer",
        "loading.flyer_thickness_m=5e-6",
        "loading.trap_length_m=6e-6",
        "loading.flyer_gap_m=2e-6",
    )
    ra, rb = s.region[s.bonds[:, 0]], s.region[s.bonds[:, 1]]
    assert np.all(ra == rb)
    assert {REGION_FLYER, REGION_SAMPLE, REGION_TRAP} == set(np.unique(s.region))
    assert np.sum(s.region == REGION_FLYER) == 5 * s.n_rows
    flyer_right = s.position_m[s.region == REGION_FLYER, 0].max()
    sample_left = s.position_m[s.region == REGION_SAMPLE, 0].min()
    assert math.isclose(sample_left - flyer_right, s.spacing_m / 2 + 2e-6)
    p = dense("loading.piston_columns=2")
    ra, rb = p.region[p.bonds[:, 0]], p.region[p.bonds[:, 1]]
    assert np.sum(p.region == REGION_PISTON) == 2 * p.n_rows
    assert np.any((ra == REGION_PISTON) & (rb == REGION_SAMPLE))


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("porosity", [0.02, 0.093, 0.2])
def test_porosity_within_tolerance(seed, porosity):
    cfg = small_config(f"seed={seed}", f"voids.porosity={porosity}")
    s = build_sample(cfg)[0]
    assert abs(s.porosity - porosity) <= cfg.voids.tolerance
    removed = s.void_sites.sum()
    n_sample_sites = np.sum(s.region == REGION_SAMPLE) + removed
    assert math.isclose(s.porosity, removed / n_sample_sites)


def test_voids_never_overlap_and_carve_exactly_their_discs():
    s = small_sample("voids.porosity=0.3", "voids.min_gap_m=1e-6", "seed=4")
    c, d, H = s.void_center_m, s.void_diameter_m, s.width_m
    dx = c[:, None, 0] - c[None, :, 0]
    dy = np.abs(c[:, None, 1] - c[None, :, 1]) % H
    dist = np.hypot(dx, np.minimum(dy, H - dy))
    np.fill_diagonal(dist, np.inf)
    assert np.all(dist >= (d[:, None] + d[None, :]) / 2 + 1e-6 - 1e-12)
    # no surviving sample particle lies inside a void; every void removed what it covers
    xy = s.position_m[s.region == REGION_SAMPLE]
    for (cx, cy), dia, n in zip(c, d, s.void_sites, strict=True):
        ddy = np.abs(xy[:, 1] - cy) % H
        r2 = (xy[:, 0] - cx) ** 2 + np.minimum(ddy, H - ddy) ** 2
        assert np.all(r2 >= (dia / 2) ** 2)
        assert abs(n - math.pi * dia**2 / 4 / (s.spacing_m**2 * math.sqrt(3) / 2)) < 0.1 * n


def test_voids_wrap_across_the_periodic_edge():
    cfg = load_config(
        None,
        [
            "lattice.length_m=60e-6",
            "lattice.width_m=40e-6",
            "grains.enabled=false",
            "voids.explicit=[{x_m=30e-6, y_m=0.0, diameter_m=10e-6}]",
        ],
    )
    s = build_sample(cfg)[0]
    rows = s.lattice_row[s.region == REGION_SAMPLE]
    n_full = s.n_rows * (s.n_cols - 2)
    assert s.void_sites[0] > 60 and np.sum(rows == 0) < n_full / s.n_rows
    assert np.sum(rows == s.n_rows - 1) < n_full / s.n_rows


def test_unreachable_porosity_is_an_error_not_a_hang():
    cfg = small_config("voids.porosity=0.3", "voids.max_attempts=20")
    with pytest.raises(PorosityUnreachable, match="max_attempts"):
        build_sample(cfg)


def test_grain_count_and_size(porous_sample):
    s, cfg = porous_sample, small_config()
    area = (s.n_cols + 0.5) * s.spacing_m * s.width_m  # seeds span the staggered rows
    assert abs(s.n_grains - area / cfg.grains.size_m**2) <= 1
    occupied = len(np.unique(s.grain_id))
    assert occupied >= 0.95 * s.n_grains
    site_area = s.spacing_m**2 * math.sqrt(3) / 2
    mean_area = s.n_particles * site_area / occupied
    assert 0.8 < mean_area / cfg.grains.size_m**2 < 1.2


@pytest.mark.parametrize("size_um", [5, 10, 20])
def test_gb_fraction_matches_poisson_voronoi(size_um):
    # Poisson-Voronoi boundary length per area is 2 / D; a random line of length L cuts
    # (4 sqrt3 / (pi l)) L bonds of the triangular lattice, which has 2 sqrt3 / l^2 bonds
    # per area: the GB bond fraction is 4 l / (pi D).
    cfg = load_config(
        None, ["lattice.length_m=300e-6", "lattice.width_m=200e-6", f"grains.size_m={size_um}e-6"]
    )
    s = build_sample(cfg)[0]
    expected = 4 * s.spacing_m / (math.pi * size_um * 1e-6)
    assert abs(s.gb_bond_fraction / expected - 1) < 0.15


def test_thresholds_follow_read_shockley(porous_sample):
    s, cfg = porous_sample, small_config()
    l, t = s.spacing_m, s.thickness_m
    u_grain = cfg.fracture.grain_energy_j_m2 * l * t / 2
    u_hagb = cfg.fracture.gb_energy_j_m2 * l * t / 2
    cls, thr = s.bond_class, s.bond_threshold_j
    assert np.all(thr[cls == BOND_GRAIN] == u_grain)
    assert np.allclose(thr[cls == BOND_HIGH_ANGLE_GB], u_hagb, rtol=1e-12)
    low = thr[cls == BOND_LOW_ANGLE_GB]
    assert low.size > 0 and np.all((low > u_hagb) & (low <= u_grain))
    a, b = s.grain_id[s.bonds[:, 0]], s.grain_id[s.bonds[:, 1]]
    theta = misorientation_deg(s.grain_orientation_deg[a], s.grain_orientation_deg[b])
    m = cls == BOND_LOW_ANGLE_GB
    order = np.argsort(theta[m])
    assert np.all(np.diff(thr[m][order]) <= 1e-30)  # weaker with misorientation
    assert np.all(theta[cls == BOND_HIGH_ANGLE_GB] >= cfg.fracture.gb_critical_angle_deg)
    frac_hagb = np.mean(cls[cls != BOND_GRAIN] == BOND_HIGH_ANGLE_GB)
    assert 0.35 < frac_hagb < 0.65  # uniform orientations: P(theta >= 15 of 30) = 1/2


def test_each_grain_boundary_bond_has_its_read_shockley_threshold(porous_sample):
    """Bond by bond, written out again here (not through grains.read_shockley or
    misorientation_deg): θ = the grains' orientation difference folded into [0°, 30°]
    (orientations are modulo 60°, the lattice's symmetry), x = θ / θ_m, and
    U = U_s − (U_s − U_s^HAGB) x (1 − ln x) below θ_m, U_s^HAGB from θ_m on; U_s = G_c l t / 2."""
    s, cfg = porous_sample, small_config()
    fr = cfg.fracture
    l, t = s.spacing_m, s.thickness_m
    u_grain, u_hagb = fr.grain_energy_j_m2 * l * t / 2, fr.gb_energy_j_m2 * l * t / 2
    gi, gj = s.grain_id[s.bonds[:, 0]], s.grain_id[s.bonds[:, 1]]
    gb = np.flatnonzero(gi != gj)
    assert len(gb) > 100
    for b in gb:
        d = abs(float(s.grain_orientation_deg[gi[b]]) - float(s.grain_orientation_deg[gj[b]]))
        d %= 60.0
        theta = min(d, 60.0 - d)
        x = theta / fr.gb_critical_angle_deg
        f = 1.0 if x >= 1 else (x * (1 - math.log(x)) if x > 0 else 0.0)
        want = u_grain - (u_grain - u_hagb) * f
        assert s.bond_threshold_j[b] == pytest.approx(want, rel=1e-12, abs=0), (b, theta)
        expected_class = BOND_HIGH_ANGLE_GB if x >= 1 else BOND_LOW_ANGLE_GB
        assert s.bond_class[b] == expected_class, (b, theta)
    assert np.all(s.bond_threshold_j[gi == gj] == u_grain)


def test_read_shockley_shape():
    x = np.array([0.0, 0.25, 0.5, 1.0, 2.0])
    f = read_shockley(x)
    assert f[0] == 0 and f[3] == 1 and f[4] == 1
    assert math.isclose(f[2], 0.5 * (1 - math.log(0.5)))
    assert np.all(np.diff(f) >= 0)


def test_misorientation_folds_into_0_30():
    assert misorientation_deg(
        np.array([0.0, 5.0, 59.0]), np.array([50.0, 40.0, 1.0])
    ).tolist() == pytest.approx([10.0, 25.0, 2.0])


def test_same_config_same_sample_bitwise():
    a, b = small_sample("seed=11"), small_sample("seed=11")
    assert a.content_sha256() == b.content_sha256()
    for name in a.ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None and y is None) or np.array_equal(x, y)
    assert small_sample("seed=12").content_sha256() != a.content_sha256()


def test_grains_off_carries_no_grain_data_and_keeps_the_voids():
    on, off = small_sample("seed=5"), small_sample("seed=5", "grains.enabled=false")
    assert off.grain_id is None and off.grain_seed_m is None and off.n_grains == 0
    assert np.all(off.bond_class == BOND_GRAIN) and off.gb_bond_fraction == 0
    assert np.array_equal(on.void_center_m, off.void_center_m)
    assert np.array_equal(on.bonds, off.bonds)

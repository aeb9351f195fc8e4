"""Stress and motion maps, virtual gauges and the run comparison, on synthetic data of known
answer (lsmshock.analysis.fields, .gauges, .compare)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from lsmshock.analysis.compare import (
    SUMMARY_COLUMNS,
    comparison_axis,
    comparison_table,
    flatten,
)
from lsmshock.analysis.fields import (
    cell_mean,
    field_map,
    max_shear_stress,
    relative_velocity,
)
from lsmshock.analysis.gauges import (
    GAUGE_COLUMNS,
    gauge_members,
    gauge_readings,
    gauge_rows,
    rear_surface,
    rear_velocity,
)

# ---------------------------------------------------------------- τ_max


def test_max_shear_stress_known_tensors():
    s = 1e9
    stress = np.array(
        [
            [0.0, 0.0, s],  # pure shear: τ_max = s
            [-s, 0.0, 0.0],  # uniaxial: τ_max = s / 2 (without the 1/2: s)
            [-s, -s, 0.0],  # equibiaxial: no shear (a sum σxx + σyy would give s)
            [3 * s, -s, 1.5 * s],  # radius of Mohr's circle: √(2² + 1.5²) s = 2.5 s
        ]
    )
    np.testing.assert_allclose(max_shear_stress(stress), [s, s / 2, 0.0, 2.5 * s], atol=1e-3)


def test_max_shear_stress_does_not_depend_on_axes():
    # rotating the tensor keeps τ_max (a formula missing the σxy term would change)
    sig = np.array([[-2e9, 5e8], [5e8, 1e8]])
    out = []
    for th in np.linspace(0, np.pi, 7):
        c, s = np.cos(th), np.sin(th)
        r = np.array([[c, -s], [s, c]])
        t = r @ sig @ r.T
        out.append([t[0, 0], t[1, 1], t[0, 1]])
    tau = max_shear_stress(np.array(out))
    np.testing.assert_allclose(tau, tau[0], rtol=1e-12)
    np.testing.assert_allclose(tau[0], 0.5 * abs(np.diff(np.linalg.eigvalsh(sig))[0]), rtol=1e-12)


# ---------------------------------------------------------------- relative velocity


def _grid(nx_cells, ny_cells, cell, per_side=4):
    """Particles on a grid, per_side² per cell, symmetric in each cell (centroid = centre)."""
    h = cell / per_side
    xs = (np.arange(nx_cells * per_side) + 0.5) * h
    ys = (np.arange(ny_cells * per_side) + 0.5) * h
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel()])


def test_relative_velocity_of_a_translation_is_zero_next_to_a_hole():
    cell, width = 2e-6, 40e-6
    pos = _grid(40, 20, cell)
    hole = np.hypot(pos[:, 0] - 30e-6, pos[:, 1] - 20e-6) < 5e-6
    pos = pos[~hole]
    # cells with no particle left, counted directly
    kx, ky = (pos[:, 0] // cell).astype(int), (pos[:, 1] // cell).astype(int)
    occupied = np.zeros((20, 40), dtype=bool)
    occupied[ky, kx] = True
    # the first row of cells drifted across the periodic boundary (positions unwrapped)
    pos[pos[:, 1] < cell, 1] += width
    vel = np.tile([350.0, -20.0], (len(pos), 1))
    X, Y, U, V = relative_velocity(pos, vel, (0, 80e-6, 0, width), cell, 3, width)
    assert U.shape == (20, 40) and X.shape == U.shape
    np.testing.assert_allclose(X[0, :3], [1e-6, 3e-6, 5e-6])
    np.testing.assert_allclose(Y[:3, 0], [1e-6, 3e-6, 5e-6])
    # NaN exactly in the empty cells of the hole; without the fold of y the first row of
    # cells would be empty too
    assert 5 < (~occupied).sum() < 30
    np.testing.assert_array_equal(np.isnan(U), ~occupied)
    np.testing.assert_array_equal(np.isnan(V), ~occupied)
    # every other cell reads zero; counting empty cells as zero velocity in the local mean
    # would leave arrows of up to ~100 m/s around the hole
    np.testing.assert_allclose(U[occupied], 0.0, atol=1e-9)
    np.testing.assert_allclose(V[occupied], 0.0, atol=1e-9)


def test_relative_velocity_shows_a_rotating_patch_with_its_circulation():
    cell, omega = 2e-6, 1e7  # rad/s, counterclockwise
    pos = _grid(30, 30, cell)
    c = np.array([31e-6, 31e-6])  # centre of cell (15, 15)
    d = pos - c
    patch = np.all(np.abs(d) < 7e-6, axis=1)  # cells 12..18 in x and y, whole
    vel = np.tile([500.0, 30.0], (len(pos), 1))
    vel[patch] += omega * np.column_stack([-d[patch, 1], d[patch, 0]])
    # block of 13 x 13 cells: around each cell of the loop below it holds the whole patch,
    # whose rotation averages to zero, so the local mean is the translation exactly
    X, Y, U, V = relative_velocity(pos, vel, (0, 60e-6, 0, 60e-6), cell, 6, 200e-6)
    loop = [(i, -2) for i in range(-2, 2)] + [(2, j) for j in range(-2, 2)]
    loop += [(i, 2) for i in range(2, -2, -1)] + [(-2, j) for j in range(2, -2, -1)]
    loop.append(loop[0])
    circ = 0.0
    for (i0, j0), (i1, j1) in zip(loop[:-1], loop[1:], strict=True):
        a, b = (15 + j0, 15 + i0), (15 + j1, 15 + i1)  # (row = y, column = x)
        dx, dy = X[b] - X[a], Y[b] - Y[a]
        circ += 0.5 * ((U[a] + U[b]) * dx + (V[a] + V[b]) * dy)
    # rigid rotation: Γ = 2 ω × area of the loop = 2 ω (4 cells)²; the sign says
    # counterclockwise (v − mean reversed, or U and V swapped, flip or kill it; a local mean
    # of one cell, mean_cells ignored, gives 0)
    np.testing.assert_allclose(circ, 2 * omega * (4 * cell) ** 2, rtol=1e-9)
    # inside the patch the arrows are the rotation itself: at the cell right of the centre
    np.testing.assert_allclose([U[15, 17], V[15, 17]], [0.0, omega * 2 * cell], atol=1e-6)
    # far from the patch (its block does not reach the patch) the translation is removed
    np.testing.assert_allclose([U[2, 2], V[2, 2]], [0.0, 0.0], atol=1e-9)


def test_cell_mean_averages_the_spin_on_the_velocity_maps_cells():
    """The spin map (rotational law): ω averaged per cell of the relative-velocity grid,
    NaN in empty cells, y folded into the period, and the cells' extent returned (here
    past the window's x1: 2.5 cells of 1 µm cover it with 3)."""
    um = 1e-6
    pos = np.array([[0.5, 0.5], [0.2, 0.7], [1.5, 0.5], [2.2, 1.9], [0.4, 11.6]]) * um
    omega = np.array([1.0, 3.0, -4.0, 7.0, 5.0])  # rad/s
    # the last particle sits at y = 11.6 µm = 1.6 µm + one period of 10 µm: cell (1, 0)
    mean, extent = cell_mean(pos, omega, (0, 2.5 * um, 0, 2 * um), um, 10 * um)
    want = [[2.0, -4.0, np.nan], [5.0, np.nan, 7.0]]  # row = y cell, column = x cell
    np.testing.assert_array_equal(mean, want)
    np.testing.assert_allclose(extent, (0, 3 * um, 0, 2 * um), rtol=0, atol=1e-18)
    # the same cells as the arrows: X, Y of relative_velocity have its shape
    X, _, _, _ = relative_velocity(
        pos, np.zeros_like(pos), (0, 2.5 * um, 0, 2 * um), um, 1, 10 * um
    )
    assert X.shape == mean.shape
    # a window over the whole width resizes the y cells to tile the period: 10 / 3 µm
    full, extent = cell_mean(pos, omega, (0, 2.5 * um, 0, 10 * um), 3 * um, 10 * um)
    assert full.shape == (3, 1) and extent[3] == pytest.approx(10 * um)
    np.testing.assert_allclose(full[:, 0], [(1 + 3 - 4 + 7 + 5) / 5, np.nan, np.nan])
    with pytest.raises(ValueError, match="values"):
        cell_mean(pos, omega[:-1], (0, 2.5 * um, 0, 2 * um), um, 10 * um)


def test_field_map_folds_y_and_averages():
    width = 10e-6
    x = np.array([1e-6, 1.5e-6, 1e-6, 6e-6])
    y = np.array([1e-6, 2e-6, -0.5e-6, 6e-6 + 2 * width])  # third: 9.5 µm; fourth: 6 µm
    v = np.array([1.0, 3.0, 5.0, 7.0])
    img = field_map(x, y, v, np.array([0, 5e-6, 10e-6]), np.array([0, 5e-6, 10e-6]), width)
    # without the fold the last two particles fall outside and leave NaN where 5 and 7 are
    expected = np.array([[2.0, np.nan], [5.0, 7.0]])
    np.testing.assert_allclose(img, expected)


# ---------------------------------------------------------------- gauges


def _lattice(nx, ny, l=1.0):
    """Triangular lattice with rows along x, alternate rows shifted by l/2."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    x = i * l + 0.5 * l * (j % 2)
    y = j * l * math.sqrt(3) / 2
    return np.column_stack([x.ravel(), y.ravel()]).astype(np.float64)


def test_gauge_members_are_sample_particles_by_initial_x():
    x0 = np.array([[0.0, 0], [1.0, 0], [1.4, 1], [2.0, 0], [1.2, 2], [5.0, 0]])
    region = np.array([0, 0, 0, 0, 1, 0], dtype=np.uint8)  # particle 4 is piston
    m = gauge_members(x0, region, [1.2, 5.0], 0.25)
    # |x0 − 1.2| <= 0.25: particles 1 (1.0) and 2 (1.4); not the piston particle at 1.2
    assert [list(a) for a in m] == [[1, 2], [5]]
    with pytest.raises(ValueError, match="gauge at x0 = 3 m"):
        gauge_members(x0, region, [1.2, 3.0], 0.25)


def test_gauge_readings_are_member_means():
    members = [np.array([0, 2]), np.array([1, 2, 3])]  # gauges may share particles
    position = np.array([[1.0, 0], [2.0, 0], [4.0, 9], [6.0, 0]])
    stress = np.array([[-1e9, -2e8, 5], [-3e9, 0, 5], [-2e9, -4e8, 5], [-1e9, 2e8, 5]])
    velocity = np.array([[10.0, 1], [20.0, 1], [40.0, 1], [60.0, 1]])
    r = gauge_readings(members, position, stress, velocity)
    np.testing.assert_allclose(r.x_m, [2.5, 4.0])  # (1 + 4)/2, (2 + 4 + 6)/3
    np.testing.assert_allclose(r.sigma_xx_pa, [-1.5e9, -2e9])
    np.testing.assert_allclose(r.sigma_yy_pa, [-3e8, -2e8 / 3])  # (0 − 4e8 + 2e8)/3
    np.testing.assert_allclose(r.vx_m_s, [25.0, 40.0])
    rows = gauge_rows(1e-8, [0.5, 1.5], r)
    assert [list(row) for row in rows] == [list(GAUGE_COLUMNS)] * 2
    assert rows[1] == {
        "time_s": 1e-8,
        "gauge_x0_m": 1.5,
        "x_m": 4.0,
        "sigma_xx_pa": -2e9,
        "sigma_yy_pa": pytest.approx(-2e8 / 3),
        "vx_m_s": 40.0,
    }


def test_rear_surface_is_the_last_particle_of_every_row():
    l = 1e-6
    x0 = _lattice(10, 6, 1.0) * l
    region = np.zeros(len(x0), dtype=np.uint8)
    trap = np.array([[12 * l, 0.0], [12 * l, 1e-6]])  # a trap behind: not the sample
    x0 = np.vstack([x0, trap])
    region = np.concatenate([region, [3, 3]]).astype(np.uint8)
    rear = rear_surface(x0, region, l)
    # 6 rows, the last particle of each: x0 = 9 l (even rows) or 9.5 l (odd rows). A
    # tolerance below l/2 keeps only the 3 odd rows; one of l or more takes 12.
    assert len(rear) == 6
    np.testing.assert_allclose(np.sort(x0[rear, 0]) / l, [9, 9, 9, 9.5, 9.5, 9.5])
    velocity = np.zeros((len(x0), 2))
    velocity[rear, 0] = np.arange(6) * 10.0
    velocity[-2:, 0] = 1e4
    assert rear_velocity(rear, velocity) == pytest.approx(25.0)


# ---------------------------------------------------------------- comparison of runs


def _cfg(name, porosity, seed=7, **loading):
    return {
        "name": name,
        "seed": seed,
        "lattice": {"spacing_m": 1e-6, "length_m": 150e-6},
        "voids": {"porosity": porosity, "diameter_m": 8e-6},
        "loading": {"kind": "flyer", "velocity_m_s": 300.0, **loading},
        "analysis": {"gauges_x_m": [10e-6, 50e-6]},
    }


def _summary(p):
    return {
        "shielded_length_m": 100e-6 * p,
        "shield_ratio": p,
        "mean_damage": 0.1,
        "damaged_region_mean_damage": 0.2,
        "shielded_region_mean_damage": 0.01,
        "n_voids": 40,
        "n_collapsed": 12,
    }


def test_flatten_keeps_lists_as_values():
    flat = flatten({"a": 1, "b": {"c": {"d": 2.0}, "e": [1, 2]}})
    assert flat == {"a": 1, "b.c.d": 2.0, "b.e": [1, 2]}


def test_comparison_table_has_the_differing_keys_and_the_results():
    runs = [
        (f"p{p}", _cfg(f"p{p}", p, seed=s), _summary(p)) for s, p in enumerate((0.05, 0.093, 0.15))
    ]
    del runs[2][2]["n_collapsed"]
    table = comparison_table(runs)
    # name differs but is a label; spacing, kind, gauges are equal in all runs (a table of
    # every key would have them, one that compares only the first two runs would miss none)
    assert list(table.columns) == ["run", "seed", "voids.porosity", *SUMMARY_COLUMNS]
    assert list(table["run"]) == ["p0.05", "p0.093", "p0.15"]
    np.testing.assert_allclose(table["voids.porosity"], [0.05, 0.093, 0.15])
    np.testing.assert_allclose(table["shield_ratio"], [0.05, 0.093, 0.15])
    assert table["n_collapsed"].iloc[:2].tolist() == [12, 12]
    assert math.isnan(table["n_collapsed"].iloc[2])
    # porosity before seed, although seed comes first (the first numeric key would be seed)
    assert comparison_axis(table) == "voids.porosity"


def test_comparison_axis_falls_back_to_a_numeric_key_then_the_run():
    runs = [
        ("a", _cfg("a", 0.1, kind="piston", velocity_m_s=100.0), _summary(0.1)),
        ("b", _cfg("b", 0.1, kind="flyer", velocity_m_s=300.0), _summary(0.1)),
    ]
    table = comparison_table(runs)
    assert list(table.columns[:3]) == ["run", "loading.kind", "loading.velocity_m_s"]
    # porosity is equal: the first varying NUMERIC key, not the string kind
    assert comparison_axis(table) == "loading.velocity_m_s"
    runs = [
        ("a", _cfg("a", 0.1, kind="piston"), _summary(0.1)),
        ("b", _cfg("b", 0.1, kind="flyer"), {}),
    ]
    table = comparison_table(runs)
    assert comparison_axis(table) == "run"
    assert table[list(SUMMARY_COLUMNS)].iloc[1].isna().all()
    assert isinstance(table, pd.DataFrame)


def test_comparison_table_sees_a_key_missing_from_one_run():
    a, b = _cfg("a", 0.1), _cfg("b", 0.1)
    b["voids"]["min_gap_m"] = 1e-6
    table = comparison_table([("a", a, {}), ("b", b, {})])
    assert "voids.min_gap_m" in table.columns and math.isnan(table["voids.min_gap_m"].iloc[0])

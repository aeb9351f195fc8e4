"""Figures: each function on small synthetic data returns a Figure with the panels, lines
and unit-carrying labels it promises; degenerate inputs (empty tables, all-NaN columns,
no boundary) draw notes instead of raising; save writes a PNG atomically."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from lsmshock import plots
from lsmshock.plots.maps import _raster

L, W = 2e-3, 0.2e-3  # sample length and width (m)
C_P, C_D = 7000.0, 3000.0  # precursor and deformation-wave speeds (m/s)


def lines(ax):
    """The data lines of an axes (zero lines and other helpers are labelled '_...')."""
    return [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]


def notes(fig):
    return [t.get_text() for ax in fig.axes for t in ax.texts]


@pytest.fixture(autouse=True)
def _close_all():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture
def profiles():
    x = np.linspace(0, L, 101)
    rows = []
    for t in (50e-9, 100e-9, 150e-9, 200e-9):
        behind = x < C_D * t
        rows.append(
            pd.DataFrame(
                {
                    "time_s": t,
                    "x_m": x,
                    "sigma_xx_pa": np.where(x < C_P * t, -1e9, 0) - 4e9 * behind,
                    "sigma_yy_pa": -1e9 * behind,
                    "vx_m_s": 300.0 * behind,
                    "damage": 0.3 * behind,
                }
            )
        )
    return pd.concat(rows, ignore_index=True)


@pytest.fixture
def fronts():
    t = np.linspace(20e-9, 300e-9, 15)
    d = np.where(t < 250e-9, 1e-5 + C_D * t, np.nan)  # the deformation wave dies at 250 ns
    return pd.DataFrame(
        {
            "time_s": t,
            "precursor_x_m": np.minimum(C_P * t, L),
            "deformation_x_m": d,
            "precursor_stress_pa": -1e9,
            "hugoniot_stress_pa": np.where(np.isfinite(d), -5e9, np.nan),
            "hugoniot_vx_m_s": np.where(np.isfinite(d), 300.0, np.nan),
            "peak_stress_pa": -5.5e9,
        }
    )


WAVES = {
    "precursor_speed_m_s": C_P,
    "deformation_speed_m_s": C_D,
    "deformation_vanish_time_s": 250e-9,
    "deformation_vanish_x_m": C_D * 250e-9,
}


def particles(n_side=60):
    """A dense triangular patch, L × W, with a 40 µm hole in it (x, y, damage = x / L)."""
    l = W / n_side
    r, c = np.mgrid[0:n_side, 0 : int(L / l)]
    x = ((c + 0.5 * (r % 2)) * l).ravel()
    y = (r * l * np.sqrt(3) / 2).ravel() * (W / (n_side * l * np.sqrt(3) / 2))
    keep = np.hypot(x - L / 2, y - W / 2) > 20e-6
    return x[keep], y[keep], (x / L)[keep]


def test_profiles_one_line_per_time_and_units(profiles):
    fig = plots.profiles_figure(profiles, [50e-9, 102e-9, 190e-9])
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    for ax in fig.axes:
        assert len(lines(ax)) == 3  # a wrong frame selection (all rows) would draw 1 or 4
    assert "GPa" in fig.axes[0].get_ylabel() and "m/s" in fig.axes[2].get_ylabel()
    assert "mm" in fig.axes[-1].get_xlabel()
    # nearest frame: 102 ns -> the 100 ns frame, 190 ns -> 200 ns, as labels and data
    labels = [ln.get_label() for ln in lines(fig.axes[0])]
    assert labels == ["t = 50 ns", "t = 100 ns", "t = 200 ns"]
    y = lines(fig.axes[0])[2].get_ydata()
    assert y.max() == pytest.approx(5.0)  # compression drawn positive, in GPa (not −5e9)


def test_profiles_degenerate(profiles):
    fig = plots.profiles_figure(profiles.iloc[0:0], [1e-7])
    assert "no profiles" in notes(fig)
    fig = plots.profiles_figure(profiles.drop(columns="damage"), [1e-7])
    assert "no damage data" in notes(fig)
    plots.profiles_figure(None, [])


def test_profiles_robust_vx_trap_and_snapped_times(profiles):
    """A debris spike (−670 m/s in one bin) does not set the vx axis and is counted; the
    sample's rear face and the trap are marked; asked times that are no frame's say so."""
    spiked = profiles.copy()
    spiked.loc[spiked.index[5], "vx_m_s"] = -670.0
    fig = plots.profiles_figure(spiked, [50e-9, 102e-9], sample_length_m=L, trap_x_m=(L, L + 2e-4))
    lo, hi = fig.axes[2].get_ylim()
    assert -100 < lo < 0 and 300 < hi < 400  # the 0-300 m/s signal fills the axis
    assert any("1 outlier point(s) clipped" in t and "-670" in t for t in notes(fig))
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    assert "sample | trap (initial x)" in labels
    assert any(p.get_label() == "trap" for p in fig.axes[0].patches)
    title = fig.axes[0].get_title(loc="left")
    assert "snapped" in title and "102 → 100" in title
    fig = plots.profiles_figure(profiles, [50e-9, 100e-9], sample_length_m=L)
    assert fig.axes[0].get_title(loc="left") == ""  # frame times asked: nothing snapped
    assert not notes(fig)  # no outlier, nothing clipped
    assert "sample rear face (initial x)" in [ln.get_label() for ln in fig.axes[0].get_lines()]


def test_run_title_names_the_run(profiles):
    fig = plots.profiles_figure(profiles, [1e-7])
    plots.run_title(fig, "pzt_9p3")
    assert fig.get_suptitle() == "pzt_9p3"


def test_fronts_points_fits_and_vanish_point(fronts):
    fig = plots.fronts_figure(fronts, WAVES)
    ax = fig.axes[0]
    assert "mm" in ax.get_xlabel() and "ns" in ax.get_ylabel()
    labels = [ln.get_label() for ln in lines(ax)]
    assert "fit 7000 m/s" in labels and "fit 3000 m/s" in labels
    assert any(lab.startswith("deformation wave vanishes") for lab in labels)
    fit = next(ln for ln in lines(ax) if ln.get_label() == "fit 3000 m/s")
    # the intercept is fitted (10 µm here), and the line ends at the vanish time
    x_mm, t_ns = fit.get_data()
    assert t_ns[-1] == pytest.approx(250.0)
    assert x_mm[-1] == pytest.approx((1e-5 + C_D * 250e-9) * 1e3, rel=1e-6)
    assert "GPa" in fig.axes[1].get_ylabel() and "m/s" in fig.axes[2].get_ylabel()


def test_fronts_degenerate(fronts):
    nan = fronts.assign(deformation_x_m=np.nan, hugoniot_stress_pa=np.nan)
    plots.fronts_figure(nan, {"precursor_speed_m_s": None, "deformation_vanish_time_s": None})
    fig = plots.fronts_figure(fronts.iloc[0:0], None)
    assert "no fronts found" in notes(fig) and "no amplitudes" in notes(fig)


def test_fronts_without_deformation_wave_draw_no_velocity_axis(fronts):
    """An elastic run has no Hugoniot state: no empty 'Hugoniot particle velocity' axis."""
    elastic = fronts.assign(deformation_x_m=np.nan, hugoniot_stress_pa=np.nan)
    fig = plots.fronts_figure(elastic.assign(hugoniot_vx_m_s=np.nan), WAVES)
    assert len(fig.axes) == 2
    assert not any("particle velocity" in ax.get_ylabel() for ax in fig.axes)


def collapse_table():
    a = np.arange(10) * L / 10
    r = np.array([1, 1, 1, np.nan, 1, 0.6, 0.2, 0, 0, 0])
    return pd.DataFrame(
        {
            "segment_start_m": a,
            "segment_end_m": a + L / 10,
            "n_voids": np.where(np.isnan(r), 0, 5),
            "n_collapsed": np.nan_to_num(r * 5),
            "r_collapse": r,
            "mean_damage": np.linspace(0.4, 0.0, 10),
        }
    )


def test_collapse_bars_damage_and_shielded_region():
    fig = plots.collapse_figure(collapse_table(), 1.4e-3, L)
    ax, ax2 = fig.axes
    assert len(ax.patches) == 9 + 1  # 9 segments with voids (the NaN one has none) + the span
    assert len(lines(ax2)) == 1 and "mm" in ax.get_xlabel()
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("shielded: 0.60 mm, ratio 0.30" in s for s in legend)


def test_collapse_degenerate():
    fig = plots.collapse_figure(collapse_table(), None, L)
    assert fig.axes[0].get_title() == "no shielded region found"
    plots.collapse_figure(collapse_table().assign(r_collapse=np.nan, mean_damage=np.nan), 1e-3, L)
    fig = plots.collapse_figure(pd.DataFrame(), None, L)
    assert "no collapse data" in notes(fig)


def test_cracks_and_fragment_sizes():
    t = np.linspace(0, 800e-9, 9)
    cracks = pd.DataFrame(
        {
            "time_s": t,
            "broken_bonds": 1e12 * t,
            "transgranular": 4e11 * t,
            "intergranular": 6e11 * t,
            "n_fragments": 1 + 1e10 * t,
        }
    )
    fig = plots.cracks_figure(cracks)
    assert [len(lines(ax)) for ax in fig.axes] == [3, 1]
    assert "ns" in fig.axes[1].get_xlabel()
    assert "no crack data" in notes(plots.cracks_figure(cracks.iloc[0:0]))

    sizes = np.concatenate([np.ones(500, int), np.full(50, 10), np.full(5, 100), [20000]])
    fig = plots.fragment_sizes_figure(sizes)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    x, y = lines(ax)[0].get_data()
    # size-1 fragments: 500 in a bin one size wide; a wrong density (counts only) would
    # still give 500, so check the largest bin: 1 fragment spread over a wide bin (< 1)
    assert x[0] == pytest.approx(1.0) and y[0] == pytest.approx(500.0) and y[-1] < 1.0
    assert "no fragments" in notes(plots.fragment_sizes_figure(np.array([], int)))
    plots.fragment_sizes_figure(None)


def test_gauges_lines_per_gauge_and_rear_velocity():
    t = np.linspace(0, 400e-9, 41)
    g = pd.concat(
        [
            pd.DataFrame(
                {
                    "time_s": t,
                    "gauge_x0_m": x0,
                    "x_m": x0,
                    "sigma_xx_pa": -5e9 * (t > x0 / C_D),
                    "sigma_yy_pa": -1e9 * (t > x0 / C_D),
                    "vx_m_s": 300.0 * (t > x0 / C_D),
                }
            )
            for x0 in (0.25e-3, 0.5e-3, 1e-3)
        ]
    )
    fig = plots.gauges_figure(g, t, 600.0 * (t > L / C_P))
    assert [len(lines(ax)) for ax in fig.axes] == [3, 3, 3, 1]
    assert "GPa" in fig.axes[0].get_ylabel() and "ns" in fig.axes[3].get_xlabel()
    fig = plots.gauges_figure(g.iloc[0:0], None, None)
    assert notes(fig).count("no gauges") == 3 and "no rear-velocity record" in notes(fig)


def test_particle_map_is_an_image_with_white_holes():
    x, y, d = particles()
    # raster directly: the hole (40 µm across, 13 pixels of ~5 µm) is empty, the rest full
    img = _raster(x, y, d, W, (0, L), 5e-6)
    assert np.isnan(img[20, 200]) and np.isfinite(img[2, 10])  # centre (1 mm, 0.1 mm)
    assert np.isfinite(img).mean() > 0.95  # a pixel too small for the spacing would leave holes
    fig = plots.particle_map_figure(x, y + W, d, W, "damage", vmin=0, vmax=1)  # y folded
    ax, cbar = fig.axes
    im = ax.get_images()[0]
    assert im.get_array().shape[1] > 100 and np.ma.count_masked(im.get_array()) > 0
    assert "mm" in ax.get_xlabel() and cbar.get_xlabel() == "damage"  # a bar below the strip
    fig = plots.particle_map_figure(x, y, (x * 1e6).astype(int), W, "fragment", categorical=True)
    assert len(fig.axes) == 1  # no colour bar for labels
    fig = plots.particle_map_figure([], [], [], W, "damage")
    assert "no particles to show" in notes(fig)


def test_damage_maps_stacked_with_one_colour_bar():
    x, y, d = particles(30)
    fig = plots.damage_maps_figure([(t, x, y, d * t / 3e-7) for t in (1e-7, 2e-7, 3e-7)], W)
    assert len(fig.axes) == 4 and [len(ax.get_images()) for ax in fig.axes[:3]] == [1, 1, 1]
    assert fig.axes[0].get_title(loc="left").startswith("t = 100 ns")
    assert "no frames" in notes(plots.damage_maps_figure([], W))


def test_fragments_removed_and_relative_velocity():
    x, y, _ = particles(30)
    labels = (x > L / 2).astype(int)
    fig = plots.fragments_removed_figure(x, y, x < 1.5e-3, labels, W)
    assert len(fig.axes) == 2
    top, bottom = (ax.get_images()[0].get_array() for ax in fig.axes)
    assert np.ma.count_masked(bottom) > np.ma.count_masked(top)  # the removed part is white
    X, Y = np.meshgrid(np.linspace(0, 1e-4, 12), np.linspace(0, 1e-4, 12))
    U, V = -(Y - 5e-5) * 1e6, (X - 5e-5) * 1e6  # a vortex, up to 50 m/s
    fig = plots.relative_velocity_figure(X, Y, U, V, np.ones((5, 5)), (0, 1e-4, 0, 1e-4))
    assert len(fig.axes) == 2 and "µm" in fig.axes[0].get_xlabel()
    fig = plots.relative_velocity_figure(X, Y, U * np.nan, V)
    assert "no relative velocity to show" in notes(fig)


def test_relative_velocity_over_the_spin_map():
    """A rotational-law run's map: the arrows over the cell-mean ω, on a diverging colour
    bar in rad/s symmetric about 0, the image on the cells' own extent."""
    from lsmshock.plots.maps import spin_limits

    X, Y = np.meshgrid(np.linspace(0.5e-6, 9.5e-6, 10), np.linspace(0.5e-6, 9.5e-6, 10))
    U, V = -(Y - 5e-6) * 1e7, (X - 5e-6) * 1e7
    omega = np.full(X.shape, 2e7)
    omega[0, 0], omega[9, 9] = np.nan, -3e7  # an empty cell; one turning the other way
    assert spin_limits(omega) == (-3e7, 3e7)
    assert spin_limits(np.full(3, np.nan)) == (-1.0, 1.0)
    fig = plots.relative_velocity_figure(
        X, Y, U, V, omega, (0, 9e-6, 0, 9e-6),
        background_label="particle spin ω, cell mean (rad/s)", background_cmap="RdBu_r",
        background_extent=(0, 10e-6, 0, 10e-6), background_limits=spin_limits(omega),
    )  # fmt: skip
    ax, bar = fig.axes
    (im,) = ax.get_images()
    assert im.get_clim() == (-3e7, 3e7) and im.get_cmap().name.startswith("RdBu_r")
    assert im.get_extent() == pytest.approx([0, 10, 0, 10])  # µm: the cells, not the axes
    assert ax.get_xlim() == pytest.approx((0, 9))
    assert "rad/s" in bar.get_ylabel()
    assert np.ma.is_masked(im.get_array()[0, 0])  # the empty cell is white


def test_comparison_lines_per_group():
    table = pd.DataFrame(
        {
            "voids.porosity": [0.0, 0.05, 0.12, 0.0, 0.05, 0.12],
            "loading.flyer_velocity_m_s": [300.0] * 3 + [150.0] * 3,
            "shielded_length_m": [np.nan, 0.5e-3, 1e-3, np.nan, 0.8e-3, 1.5e-3],
            "shield_ratio": [np.nan, 0.25, 0.5, np.nan, 0.4, 0.75],
            "mean_damage": [0.0, 0.2, 0.4, 0.0, 0.1, 0.2],
        }
    )
    fig = plots.comparison_figure(table, "voids.porosity")
    assert [len(lines(ax)) for ax in fig.axes] == [2, 2, 2]
    assert "mm" in fig.axes[0].get_ylabel() and fig.axes[0].get_xlabel() == "voids.porosity"
    one = table.iloc[:3].drop(columns="loading.flyer_velocity_m_s")
    assert [len(lines(ax)) for ax in plots.comparison_figure(one, "voids.porosity").axes] == [1] * 3
    named = table.assign(name=["a", "b", "c", "d", "e", "f"])  # unique per row: not a group
    plots.comparison_figure(named.assign(material=["PZT"] * 6), "material")
    assert "no runs to compare" in notes(plots.comparison_figure(table.iloc[0:0], "x"))


def test_save_writes_png_atomically(tmp_path, profiles):
    path = plots.save(plots.profiles_figure(profiles, [1e-7]), tmp_path / "profiles.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["profiles.png"]  # no temp left

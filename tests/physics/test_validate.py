"""The elastic validation (lsmshock.validation, `lsmshock validate`): Walsh's relations
against hand values, the two measurements on a dense lattice, the checks, the command."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from lsmshock import validation as val
from lsmshock.cli import app
from lsmshock.config import load_config
from lsmshock.network import build_network
from lsmshock.sample import build_sample

E0, G0 = 250e9, 104e9
NU0 = E0 / (2 * G0) - 1  # 0.2019
runner = CliRunner()


# ------------------------------------------------------------------ Walsh, 2-D holes
def test_walsh_hand_values():
    # p = 0.1: E0 / 1.3; G0 / (1 + 0.8 x 104/250) = 104 / 1.3328; (0.2019 + 0.1) / 1.3
    assert val.walsh_youngs_2d(E0, 0.1) == pytest.approx(192.3077e9, rel=1e-6)
    assert val.walsh_shear_2d(G0, E0, 0.1) == pytest.approx(78.0312e9, rel=1e-5)
    assert val.walsh_poisson_2d(0.2, 0.1) == pytest.approx(0.3 / 1.3, rel=1e-12)
    assert val.walsh_youngs_2d(E0, 0.0) == E0 and val.walsh_shear_2d(G0, E0, 0.0) == G0


@pytest.mark.parametrize("p", [0.0, 0.02, 0.05, 0.1, 0.3])
def test_walsh_moduli_are_those_of_an_isotropic_plate(p):
    """The three relations are one compliance tensor: G = E / (2 (1 + ν)) at every p,
    and G predicted from Walsh's own E is Walsh's G."""
    e, g = val.walsh_youngs_2d(E0, p), val.walsh_shear_2d(G0, E0, p)
    nu = val.walsh_poisson_2d(NU0, p)
    assert g == pytest.approx(e / (2 * (1 + nu)), rel=1e-12)
    assert val.walsh_porosity_from_youngs(e, E0) == pytest.approx(p, abs=1e-12)
    assert val.walsh_shear_from_youngs(e, E0, G0) == pytest.approx(g, rel=1e-12)


def test_walsh_poisson_fixed_point_is_one_third():
    """Circular holes leave ν = 1/3 unchanged (Lutz & Zimmerman 2021); below it, ν rises."""
    assert val.walsh_poisson_2d(1 / 3, 0.2) == pytest.approx(1 / 3, rel=1e-12)
    assert val.walsh_poisson_2d(NU0, 0.1) > NU0


def test_walsh_shear_from_youngs_by_hand():
    # 1/G = 1/104 + (8/3)(1/150 - 1/250) GPa^-1 = 0.0096154 + 0.0071111 -> 59.785 GPa
    assert val.walsh_shear_from_youngs(150e9, E0, G0) == pytest.approx(59.785e9, rel=1e-4)


# ------------------------------------------------------------------ the measurements
def dense_strip(length=300e-6, width=5.2e-6, *extra):
    mode = val.Mode("t", length, width, 8e-6, (0.0,))
    cfg = val.sample_config(mode, 0.0, list(extra))
    sample, _ = build_sample(cfg)
    return mode, cfg, sample


@pytest.mark.parametrize("rise_voids", [5.0, 0.0])
def test_dense_shear_wave_speed(rise_voids):
    """c_T = √(G/ρ) = 4561 m/s within 1 %, with the raised-cosine piston and with a
    step; the step's half-amplitude point lags (Airy spreading of the lattice)."""
    mode, cfg, sample = dense_strip()
    mode = val.Mode("t", mode.length_m, mode.width_m, 8e-6, (0.0,), rise_voids=rise_voids)
    w = val.shear_wave_test(sample, cfg, mode)
    c_t = math.sqrt(G0 / 5000.0)
    assert c_t == pytest.approx(4561, abs=1)
    assert w["shear_speed_m_s"] == pytest.approx(c_t, rel=0.01)
    assert w["density_kg_m3"] == 5000.0 and w["broken_bonds"] == 0
    if rise_voids > 0:  # long waves: the lattice's continuum limit
        assert w["shear_speed_m_s"] == pytest.approx(c_t, rel=1e-3)
    else:
        assert w["shear_speed_m_s"] < c_t
    assert np.all(np.diff(w["arrival_time_s"]) > 0)  # the front moves left to right


def test_shear_wave_test_needs_a_transverse_piston():
    mode, _, sample = dense_strip()
    cfg = load_config(None, ["lattice.length_m=300e-6", "lattice.width_m=5.2e-6"])
    with pytest.raises(ValueError, match="transverse piston"):
        val.shear_wave_test(sample, cfg, mode)


@pytest.mark.parametrize("law", ["seed", "rotational"])
@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_periodic_static_test_of_a_dense_strip(plane, law):
    """Uniaxial stress of the periodic strip under either spring law: E (E / (1 − ν²) in
    plane strain) and ν, the same in tension and compression; the strip contracts
    sideways (the rotational law's lateral strain comes through its wrap bonds). The
    rotational strip is longer: its gripped end columns (x held, y and θ free) hold the
    lateral contraction back near the grips, so the ν read from the whole period is 1.2 %
    low at 60 µm, 0.6 % at 120 µm and 0.3 % at 200 µm (plane stress; E within 0.05 % at
    every length), an end effect that falls as 1 / L."""
    length = 200e-6 if law == "rotational" else 60e-6
    mode, cfg, sample = dense_strip(length, 30e-6, f"model.plane={plane}", f"model.law={law}")
    r = val.static_youngs(sample, cfg, mode)
    e_ref, _ = val.in_plane_reference(cfg)
    nu_ref = NU0 if plane == "stress" else NU0 / (1 - NU0)
    assert e_ref == pytest.approx(E0 if plane == "stress" else E0 / (1 - NU0**2))
    for key in ("youngs_tension_pa", "youngs_compression_pa"):
        assert r[key] == pytest.approx(e_ref, rel=1e-3), key
    assert r["youngs_whole_pa"] == pytest.approx(e_ref, rel=1e-2)  # grips: zigzag ends
    assert r["poisson_ratio"] == pytest.approx(nu_ref, rel=5e-3)
    (t,) = val.periodic_uniaxial_stress(sample, cfg, (1e-3,))
    assert t["lateral_strain"] == pytest.approx(-nu_ref * 1e-3, rel=5e-3)
    assert t["reaction_n"] > 0


@pytest.mark.slow
def test_load_bearing_keeps_a_dense_sample_and_cleans_a_porous_one():
    mode, cfg, sample = dense_strip(60e-6, 30e-6)
    same, removed = val.load_bearing(sample, cfg)
    assert removed == 0 and same is sample
    cfg = val.sample_config(val.QUICK, 0.1)
    sample, _ = build_sample(cfg)
    clean, removed = val.load_bearing(sample, cfg)
    assert clean.n_particles == sample.n_particles - removed
    corners, _, _ = val.triangles(build_network(clean, cfg))
    assert len(np.unique(corners)) == clean.n_particles  # every particle is in a triangle
    assert clean.porosity == pytest.approx(sample.porosity, abs=2e-3)
    assert clean.porosity >= sample.porosity
    r = val.static_youngs(clean, cfg, val.QUICK)  # non-singular
    assert np.isfinite(r["youngs_modulus_pa"]) and r["youngs_modulus_pa"] < 0.8 * E0


def test_the_rotational_seam_coupling_lets_the_period_contract():
    """Without the seam term (g = 0, k_ee = 1: the lateral strain of the period cannot
    stretch the wrap bonds' images) the rotational strip cannot contract sideways and is
    stiffer by ν²-order (constrained: E / (1 − ν²), +4 %); with it, E is the material's."""
    from lsmshock import periodic_static as ps

    mode, cfg, sample = dense_strip(200e-6, 30e-6, "model.law=rotational")
    per = val.static_youngs(sample, cfg, mode)
    assert per["youngs_tension_pa"] == pytest.approx(E0, rel=1e-3)
    coupling = ps.seam_coupling
    try:
        ps.seam_coupling = lambda s, c, net: (np.zeros(3 * net.n), 1.0)
        clamped = val.static_youngs(sample, cfg, mode)
    finally:
        ps.seam_coupling = coupling
    assert clamped["poisson_ratio"] == pytest.approx(0.0, abs=1e-6)
    assert clamped["youngs_tension_pa"] == pytest.approx(E0 / (1 - NU0**2), rel=5e-3)


def test_load_bearing_under_the_rotational_law_keeps_bonded_particles():
    """One bond holds a particle under the rotational law (stretch, shear and bending on
    its three dofs): only particles with no path of bonds to the main body go."""
    cfg = val.sample_config(val.QUICK, 0.1, ["model.law=rotational"])
    sample, _ = build_sample(cfg)
    clean, removed = val.load_bearing(sample, cfg)
    deg = np.bincount(clean.bonds.ravel(), minlength=clean.n_particles)
    assert deg.min() >= 1 and clean.n_particles == sample.n_particles - removed
    r = val.static_youngs(clean, cfg, val.QUICK)  # non-singular
    assert np.isfinite(r["youngs_modulus_pa"]) and r["youngs_modulus_pa"] < 0.8 * E0


def test_segment_porosity_counts_removed_sites():
    mode, _, sample = dense_strip(60e-6, 30e-6)
    assert val.segment_porosity(sample, *val.segment_of(sample, mode)) == 0.0
    cfg = val.sample_config(val.QUICK, 0.05)
    sample, _ = build_sample(cfg)
    eta = val.segment_porosity(sample, 0.0, sample.length_m)
    assert eta == pytest.approx(sample.porosity, abs=1e-3)


# ------------------------------------------------------------------ the checks
def row(p, e, g, g_w, broken=0):
    return {
        "target_porosity": p,
        "porosity": p,
        "segment_porosity": p,
        "youngs_tension_pa": e,
        "youngs_compression_pa": e,
        "youngs_modulus_pa": e,
        "shear_modulus_pa": g,
        "walsh_deviation": g_w / g - 1,
        "broken_bonds": broken,
    }


def failed(rows):
    return {c.name.split(" within")[0] for c in val.checks(rows, E0, G0) if not c.passed}


def test_checks_pass_and_fail_where_they_should():
    good = [row(0, 250e9, 104e9, 104e9), row(0.05, 200e9, 80e9, 81e9), row(0.1, 150e9, 60e9, 62e9)]
    assert failed(good) == set()
    bad_dense = [row(0, 253e9, 104e9, 104e9), *good[1:]]
    assert failed(bad_dense) == {"dense E (tension)", "dense E (compr.)"}
    assert failed([row(0, 250e9, 102.9e9, 104e9), *good[1:]]) == {"dense G = rho c_T^2"}
    assert failed([*good[:2], row(0.1, 210e9, 60e9, 62e9)]) == {"E falls with porosity"}
    assert failed([*good[:2], row(0.1, 150e9, 80e9, 80e9)]) == {"G falls with porosity"}
    assert failed([*good[:2], row(0.1, 150e9, 60e9, 63.1e9)]) == {"Walsh G(E)"}
    assert failed([*good[:2], row(0.1, 150e9, 60e9, 62e9, broken=1)]) == {"elastic: no bond broke"}
    assert "E falls with porosity" in failed(good[:1])  # one porosity shows no fall


# ------------------------------------------------------------------ the command
@pytest.mark.slow
@pytest.mark.parametrize("law", ["seed", "rotational"])
def test_validate_quick(tmp_path, law):
    """The quick validation holds every check (docs/model.md §9) and writes its files,
    under either spring law (docs/results/validate_quick_<law>.csv: dense E 250.01 and
    250.03 GPa; at 10 % porosity E 145.4 and 157.8 GPa, the rotational law's void rims
    keeping whole bonds)."""
    out = tmp_path / "v"
    args = ["validate", "--quick", "--out", str(out), "--threads", "1"]
    r = runner.invoke(app, [*args, "--set", f"model.law={law}"])
    assert r.exit_code == 0, r.output
    assert "all checks hold" in r.output and "FAIL" not in r.output
    assert "E 251, G 105" in r.output  # the source's dense values beside the table
    for name in ("validation.csv", "validation.json", "validation.png", "config.toml"):
        assert (out / name).is_file(), name
    table = pd.read_csv(out / "validation.csv")
    assert list(table["target_porosity"]) == [0.0, 0.05, 0.1]
    assert (table["n_voids"].iloc[1:] >= 20).all()
    summary = json.loads((out / "validation.json").read_text())
    assert summary["passed"] is True and summary["mode"]["name"] == "quick"
    assert len(summary["checks"]) == 7 and all(c["passed"] for c in summary["checks"])
    assert len(summary["fronts"]) == 3
    assert not list(out.glob(".*partial"))
    assert f'law = "{law}"' in (out / "config.toml").read_text()


def test_validate_exits_1_when_a_check_fails(tmp_path, monkeypatch):
    """One porosity cannot show E and G falling: the command says so and exits 1."""
    tiny = val.Mode("quick", 60e-6, 5.2e-6, 6e-6, (0.0,))
    monkeypatch.setattr("lsmshock.workflows.validate.QUICK", tiny)
    r = runner.invoke(
        app, ["validate", "--quick", "--out", str(tmp_path / "v"), "--threads", "1", "--no-plot"]
    )
    assert r.exit_code == 1, r.output
    assert "FAIL  E falls with porosity" in r.output and "check(s) failed" in r.output
    assert json.loads((tmp_path / "v" / "validation.json").read_text())["passed"] is False


def test_validate_bad_input_exits_2(tmp_path):
    bad = ["--set", "material.density_kg_m3=-1"]
    r = runner.invoke(app, ["validate", "--quick", "--out", str(tmp_path / "a"), *bad])
    assert r.exit_code == 2 and "material.density_kg_m3" in r.output
    assert not (tmp_path / "a").exists()  # refused before anything was made
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "x").write_text("")
    r = runner.invoke(app, ["validate", "--quick", "--out", str(tmp_path / "b")])
    assert r.exit_code == 2 and "--overwrite" in r.output
    r = runner.invoke(app, ["validate", "--quick", "--out", str(tmp_path / "d"), "--threads", "99"])
    assert r.exit_code == 2 and "--threads 99" in r.output


def test_validation_figure_with_and_without_data():
    from lsmshock import plots

    table = pd.DataFrame([row(0, 250e9, 104e9, 104e9), row(0.05, 200e9, 80e9, 81e9)])
    table["shear_modulus_walsh_pa"] = [104e9, 81e9]
    ref = {"youngs_modulus_pa": E0, "shear_modulus_pa": G0, "source_dense_youngs_pa": 251e9}
    for t in (table, pd.DataFrame(), None):
        fig = plots.validation_figure(t, ref)
        assert len(fig.axes) == 3
        plots.close(fig)

"""Config schema: defaults, types, ranges, cross-field checks, overrides, messages."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from lsmshock.config import Config, config_reference, config_to_toml, load_config
from lsmshock.schema import ConfigError

ROOT = Path(__file__).resolve().parents[2]


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


def problems(path, sets=()) -> dict[str, str]:
    with pytest.raises(ConfigError) as info:
        load_config(path, list(sets))
    return dict(info.value.problems)


def test_defaults_are_the_model_material():
    cfg = load_config(None)
    assert cfg.material.youngs_modulus_pa == 250e9
    assert math.isclose(cfg.poisson_ratio, 250 / 208 - 1)
    assert cfg.thickness_m == cfg.lattice.spacing_m


@pytest.mark.parametrize("name", ["pzt_9p3", "small", "dense_piston"])
def test_shipped_configs_load(name):
    cfg = load_config(ROOT / "configs" / f"{name}.toml")
    assert cfg.name == name


@pytest.mark.parametrize("name", ["pzt_0p5", "pzt_5", "pzt_9p3", "pzt_12"])
def test_shipped_pulse_is_the_half_mm_same_material_flyers(name):
    """u_p = v_f / 2 for 2 d_f / c_L (docs/model.md §6), v_f = 300 m/s, d_f = 0.5 mm: the
    config's comments and the README's Reproduction rows rest on these numbers."""
    from lsmshock.loading import wave_speeds

    cfg = load_config(ROOT / "configs" / f"{name}.toml")
    c_l, _ = wave_speeds(cfg)
    assert cfg.loading.kind == "piston"
    assert cfg.loading.velocity_m_s == 300.0 / 2
    assert cfg.loading.pulse_duration_s == pytest.approx(2 * 0.5e-3 / c_l, rel=1e-3)
    rho = cfg.material.density_kg_m3
    assert rho * c_l * cfg.loading.velocity_m_s == pytest.approx(5.41e9, rel=1e-3)


def test_unknown_key_names_path_and_nearest(tmp_path):
    p = problems(write(tmp_path, "[voids]\nporosty = 0.1\n"))
    assert "voids.porosty" in p
    assert "did you mean voids.porosity" in p["voids.porosty"]


def test_unknown_section_suggests(tmp_path):
    p = problems(write(tmp_path, "[lattic]\nspacing_m = 1e-6\n"))
    assert "did you mean lattice" in p["lattic"]


def test_wrong_type_names_key(tmp_path):
    p = problems(write(tmp_path, '[lattice]\nspacing_m = "one micron"\n'))
    assert "expected a number" in p["lattice.spacing_m"]


def test_bool_is_not_a_number(tmp_path):
    p = problems(write(tmp_path, "[lattice]\nspacing_m = true\n"))
    assert "lattice.spacing_m" in p


def test_int_key_rejects_float(tmp_path):
    p = problems(write(tmp_path, "seed = 1.5\n"))
    assert "expected an integer" in p["seed"]


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_nan_and_inf_rejected(tmp_path, value):
    p = problems(write(tmp_path, f"[material]\ndensity_kg_m3 = {value}\n"))
    assert "finite" in p["material.density_kg_m3"]


def test_out_of_range_names_value_and_range(tmp_path):
    p = problems(write(tmp_path, "[voids]\nporosity = 0.7\n"))
    msg = p["voids.porosity"]
    assert "0.7" in msg and ">= 0" in msg and "<= 0.5" in msg


def test_bad_choice_lists_allowed(tmp_path):
    p = problems(write(tmp_path, '[model]\nplane = "membrane"\n'))
    assert "'stress'" in p["model.plane"] and "'strain'" in p["model.plane"]


def test_all_errors_reported_at_once(tmp_path):
    text = "seed = -1\n[lattice]\nspacing_m = 0\n[voids]\nporosty = 1\n"
    p = problems(write(tmp_path, text))
    assert {"seed", "lattice.spacing_m", "voids.porosty"} <= set(p)


def test_section_given_a_value(tmp_path):
    p = problems(write(tmp_path, "lattice = 3\n"))
    assert "expected a table" in p["lattice"]


def test_toml_syntax_error_gives_line_and_column(tmp_path):
    path = write(tmp_path, "[lattice]\nspacing_m = 1e-6\nlength_m = = 2\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    text = str(info.value)
    assert f"{path}:3:" in text and "line 3" in text


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_config(tmp_path / "nope.toml")
    assert "not found" in str(info.value)


def test_schema_version_from_the_future(tmp_path):
    assert "schema_version" in problems(write(tmp_path, "schema_version = 99\n"))


@pytest.mark.parametrize(
    "plane,G,ok",
    [
        ("stress", 94e9, True),
        ("stress", 93e9, False),
        ("strain", 100e9, True),
        ("strain", 99e9, False),
    ],
)
def test_poisson_ratio_admissible_range(plane, G, ok):
    # nu <= 1/3 in plane stress (G >= 93.75 GPa for E = 250), nu <= 1/4 in plane strain
    # (G >= 100 GPa): a lattice with ks >= 0 admits no more (docs/model.md §3).
    sets = [f"model.plane={plane}", f"material.shear_modulus_pa={G}"]
    if ok:
        load_config(None, sets)
    else:
        assert "nu =" in problems(None, sets)["material.shear_modulus_pa"]


def test_void_larger_than_sample():
    p = problems(None, ["lattice.width_m=40e-6", "voids.porosity=0.05", "voids.diameter_m=50e-6"])
    assert "larger than the sample" in p["voids.diameter_m"]


def test_porosity_that_cannot_be_packed():
    p = problems(None, ["voids.porosity=0.45", "voids.min_gap_m=20e-6"])
    assert "cannot be packed" in p["voids.porosity"]


def test_porosity_tolerance_unreachable_with_big_voids():
    p = problems(
        None,
        [
            "lattice.length_m=200e-6",
            "lattice.width_m=100e-6",
            "voids.porosity=0.1",
            "voids.diameter_m=40e-6",
        ],
    )
    assert "voids.tolerance" in p["voids.diameter_m"]


def test_gb_tougher_than_grain():
    assert "fracture.gb_energy_j_m2" in problems(None, ["fracture.gb_energy_j_m2=9"])


def test_explicit_voids_checked(tmp_path):
    text = (
        "[voids]\nporosity = 0.05\n"
        "[[voids.explicit]]\nx_m = 1e-4\ny_m = 1e-4\ndiameter_m = 5e-5\n"
        "[[voids.explicit]]\nx_m = 1.2e-4\ny_m = 1e-4\ndiameter_m = 5e-5\n"
        "[[voids.explicit]]\nx_m = 1e-5\ny_m = 1e-4\ndiameter_m = 5e-5\n"
    )
    p = problems(write(tmp_path, text))
    assert "not both" in p["voids.explicit"]
    assert "overlaps voids.explicit[0]" in p["voids.explicit[1]"]
    assert "does not fit" in p["voids.explicit[2]"]


def test_explicit_void_unknown_key(tmp_path):
    text = "[[voids.explicit]]\nx_m = 1e-4\ny_m = 1e-4\ndiameter = 5e-5\n"
    p = problems(write(tmp_path, text))
    assert "did you mean voids.explicit[0].diameter_m" in p["voids.explicit[0].diameter"]


def test_overrides_parse_toml_values_and_bare_strings():
    cfg = load_config(
        None,
        [
            "voids.porosity=0.05",
            "loading.kind=flyer",
            'model.plane="strain"',
            "grains.enabled=false",
            "seed=3",
        ],
    )
    assert cfg.voids.porosity == 0.05 and cfg.loading.kind == "flyer"
    assert cfg.model.plane == "strain" and cfg.grains.enabled is False and cfg.seed == 3


def test_override_errors_say_so():
    p = problems(None, ["voids.porosity=2"])
    assert "(from --set)" in p["voids.porosity"]


def test_override_into_a_value_is_refused():
    p = problems(None, ["seed.x=1"])
    assert "seed" in p


def test_override_without_equals():
    with pytest.raises(ConfigError):
        load_config(None, ["voids.porosity"])


def test_resolved_config_round_trips(tmp_path):
    cfg = load_config(ROOT / "configs" / "pzt_9p3.toml", ["voids.porosity=0.05"])
    again = load_config(write(tmp_path, config_to_toml(cfg)))
    assert again == cfg and isinstance(again, Config)


def test_config_reference_page_is_generated_from_the_schema():
    readme = (ROOT / "docs" / "config-reference.md").read_text()
    begin, end = "<!-- config-reference:begin -->\n", "<!-- config-reference:end -->"
    assert begin in readme and end in readme
    section = readme.split(begin, 1)[1].split(end, 1)[0]
    stale = "docs/config-reference.md is stale: run scripts/update_config_reference.py"
    assert section == config_reference(), stale

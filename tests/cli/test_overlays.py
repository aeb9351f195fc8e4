"""Config overlays and the shipped presets: several config files merged key by key left to
right, ``--set`` on top, the resolved config.toml naming what made it, an overlay's
problems refused naming the file and the key."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lsmshock.cli import app
from lsmshock.config import config_to_toml, load_config, made_from, merge_tables
from lsmshock.schema import ConfigError

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
PRESETS = sorted((CONFIGS / "presets").glob("*.toml"))
SMALL = CONFIGS / "small.toml"
runner = CliRunner()


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_merge_replaces_values_merges_tables_and_replaces_arrays():
    base = {"a": 1, "t": {"x": 1, "y": 2}, "arr": [{"d": 1}, {"d": 2}]}
    over = {"t": {"y": 3, "z": 4}, "arr": [{"d": 9}]}
    assert merge_tables(base, over) == {
        "a": 1,
        "t": {"x": 1, "y": 3, "z": 4},
        "arr": [{"d": 9}],
    }
    assert base["t"] == {"x": 1, "y": 2}  # the inputs are not changed


def test_later_files_win_then_set_wins(tmp_path):
    one = write(tmp_path / "one.toml", "seed = 1\n[run]\ndt_safety = 0.5\n")
    two = write(tmp_path / "two.toml", "[run]\ndt_safety = 0.3\n")
    cfg = load_config([SMALL, one, two])
    assert cfg.seed == 1 and cfg.run.dt_safety == 0.3
    assert cfg.lattice == load_config(SMALL).lattice  # untouched keys: the base's
    assert load_config([SMALL, two, one]).run.dt_safety == 0.5  # the order matters
    assert load_config([SMALL, one, two], ["run.dt_safety=0.2"]).run.dt_safety == 0.2


def test_an_overlay_problem_names_the_file_and_the_key(tmp_path):
    bad_key = write(tmp_path / "bad_key.toml", "[lattice]\nspacng_m = 1e-6\n")
    with pytest.raises(ConfigError) as exc:
        load_config([SMALL, bad_key])
    assert exc.value.source == str(bad_key)
    assert [k for k, _ in exc.value.problems] == ["lattice.spacng_m"]
    bad_value = write(tmp_path / "bad_value.toml", "[run]\ndt_safety = 7\n")
    with pytest.raises(ConfigError) as exc:
        load_config([SMALL, bad_value])
    assert exc.value.source == str(bad_value)
    assert "run.dt_safety" in str(exc.value) and "<= 1" in str(exc.value)


def test_a_merged_inconsistency_names_every_file(tmp_path):
    """Each file is fine alone; together the flyer gets a square pulse."""
    pulse = write(tmp_path / "pulse.toml", "[loading]\npulse_duration_s = 1e-7\n")
    with pytest.raises(ConfigError) as exc:
        load_config([SMALL, pulse])
    assert exc.value.source == f"{SMALL} + {pulse}"
    assert [k for k, _ in exc.value.problems] == ["loading.pulse_duration_s"]


def test_the_resolved_config_names_what_made_it(tmp_path):
    over = write(tmp_path / "over.toml", "seed = 5\n")
    sets = ["run.duration_s=2e-9"]
    text = config_to_toml(load_config([SMALL, over], sets), made_from([SMALL, over], sets))
    head = [line for line in text.splitlines() if line.startswith("#")]
    assert head[1:] == [f"#   {SMALL}", f"#   {over}", "#   --set run.duration_s=2e-9"]
    data = tomllib.loads(text)  # still a config: the header is comments
    assert data["seed"] == 5 and data["run"]["duration_s"] == 2e-9


@pytest.mark.parametrize("preset", PRESETS, ids=[p.stem for p in PRESETS])
@pytest.mark.parametrize("base", ["pzt_9p3", "pzt_0p5", "dense_piston", "small"])
def test_each_preset_loads_on_the_shipped_configs(preset, base):
    """A preset changes only the knobs of the trade, nothing of the scene."""
    base_cfg = load_config(CONFIGS / f"{base}.toml")
    cfg = load_config([CONFIGS / f"{base}.toml", preset])
    for section in ("voids", "material", "fracture", "model", "grains"):
        assert getattr(cfg, section) == getattr(base_cfg, section), section
    assert cfg.loading.velocity_m_s == base_cfg.loading.velocity_m_s


def test_presets_hold_the_settings_of_the_trade():
    """docs/tradeoff.md's rows: quick = 2 µm, dt 0.9, bare dashpot, frames every 20 ns;
    production = the shipped step and trap; reference = 1 µm, dt 0.2, a long trap."""
    cfg = {p.stem: load_config([CONFIGS / "pzt_9p3.toml", p]) for p in PRESETS}
    assert set(cfg) == {"quick", "production", "reference"}
    q, p, r = cfg["quick"], cfg["production"], cfg["reference"]
    assert (q.lattice.spacing_m, q.run.dt_safety, q.loading.trap_length_m) == (2e-6, 0.9, 0.0)
    assert q.loading.right_boundary == "absorbing" and q.output.frame_interval_s == 2e-8
    shipped = load_config(CONFIGS / "pzt_9p3.toml")
    assert (p.run, p.loading, p.contact) == (shipped.run, shipped.loading, shipped.contact)
    assert (r.lattice.spacing_m, r.run.dt_safety, r.loading.trap_length_m) == (1e-6, 0.2, 2.1e-3)


def test_run_with_an_overlay_through_the_cli(tmp_path):
    over = write(tmp_path / "short.toml", "[run]\nduration_s = 1e-9\n")
    out = tmp_path / "run"
    r = runner.invoke(
        app, ["run", str(SMALL), str(over), "--out", str(out), "--threads", "1", "--set", "seed=4"]
    )
    assert r.exit_code == 0, r.output
    text = (out / "config.toml").read_text()
    assert f"#   {over}" in text and "#   --set seed=4" in text
    cfg = load_config(out / "config.toml")
    assert cfg.run.duration_s == 1e-9 and cfg.seed == 4
    assert (out / "sample.h5").is_file() and (out / "run.json").is_file()


def test_a_bad_overlay_exits_2_before_any_directory(tmp_path):
    bad = write(tmp_path / "bad.toml", "[lattice]\nspacng_m = 1e-6\n")
    out = tmp_path / "run"
    for cmd in (["run", str(SMALL), str(bad), "--out", str(out)],
                ["build-sample", str(SMALL), str(bad), "--out", str(out)],
                ["config", "show", str(SMALL), str(bad)],
                ["validate", str(bad), "--quick", "--out", str(out)]):  # fmt: skip
        r = runner.invoke(app, cmd)
        assert r.exit_code == 2, (cmd, r.output)
        assert str(bad) in r.output and "lattice.spacng_m" in r.output
    assert not out.exists()


def test_validate_reads_the_material_of_its_config_files(tmp_path):
    from lsmshock.validation import configs
    from lsmshock.workflows.validate import mode_of

    glass = write(tmp_path / "glass.toml", "[material]\nyoungs_modulus_pa = 70e9\n")
    cfgs = configs(mode_of(True, [glass]))
    assert all(c.material.youngs_modulus_pa == 70e9 for c in cfgs)
    assert cfgs[0].lattice.length_m == 240e-6  # the sizes stay the validation's

"""The command line, through Typer's CliRunner: outputs, exit codes, messages."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from lsmshock import __version__
from lsmshock.cli import app

ROOT = Path(__file__).resolve().parents[2]
SMALL = str(ROOT / "configs" / "small.toml")
runner = CliRunner()


def test_version():
    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0 and __version__ in r.output


def test_help_shows_an_example_per_command():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0
    assert "lsmshock build-sample configs/" in r.output and "lsmshock config" in r.output
    for cmd in (["build-sample", "--help"], ["config", "show", "--help"]):
        r = runner.invoke(app, cmd)
        assert r.exit_code == 0 and "Example: lsmshock" in r.output


def test_build_sample_writes_its_directory(tmp_path):
    out = tmp_path / "s"
    r = runner.invoke(app, ["build-sample", SMALL, "--out", str(out)])
    assert r.exit_code == 0, r.output
    for name in ("sample.h5", "sample.json", "sample.png", "config.toml"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "sample.json").read_text())
    for k in (
        "n_particles",
        "n_bonds",
        "porosity",
        "n_voids",
        "n_grains",
        "gb_bond_fraction",
        "length_m",
        "width_m",
        "spacing_m",
        "thickness_m",
        "content_sha256",
    ):
        assert k in summary, k
    assert 15_000 < summary["n_particles"] < 25_000
    assert not list(out.glob(".*partial"))


def test_same_config_same_hash_through_the_cli(tmp_path):
    hashes = []
    for name in ("a", "b"):
        r = runner.invoke(app, ["build-sample", SMALL, "--out", str(tmp_path / name), "--no-plot"])
        assert r.exit_code == 0, r.output
        hashes.append(json.loads((tmp_path / name / "sample.json").read_text())["content_sha256"])
    assert hashes[0] == hashes[1]


def test_existing_directory_needs_overwrite(tmp_path):
    out = tmp_path / "s"
    args = ["build-sample", SMALL, "--out", str(out), "--no-plot"]
    assert runner.invoke(app, args).exit_code == 0
    r = runner.invoke(app, args)
    assert r.exit_code == 2 and "--overwrite" in r.output
    assert runner.invoke(app, [*args, "--overwrite"]).exit_code == 0


def test_set_override_is_applied_and_recorded(tmp_path):
    out = tmp_path / "s"
    r = runner.invoke(
        app,
        ["build-sample", SMALL, "--out", str(out), "--no-plot", "--set", "grains.enabled=false"],
    )
    assert r.exit_code == 0, r.output
    assert "enabled = false" in (out / "config.toml").read_text()
    assert json.loads((out / "sample.json").read_text())["n_grains"] == 0


def test_bad_config_exits_2_naming_the_key(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[voids]\nporosity = 0.9\n[lattice]\nspacng_m = 1e-6\n")
    r = runner.invoke(app, ["build-sample", str(p), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2
    assert "voids.porosity" in r.output and "lattice.spacng_m" in r.output
    assert "Traceback" not in r.output
    assert not (tmp_path / "o").exists()


def test_missing_and_malformed_files_exit_2(tmp_path):
    r = runner.invoke(app, ["config", "show", str(tmp_path / "none.toml")])
    assert r.exit_code == 2 and "not found" in r.output
    p = tmp_path / "syntax.toml"
    p.write_text("[lattice\n")
    r = runner.invoke(app, ["config", "show", str(p)])
    assert r.exit_code == 2 and "line 1" in r.output


def test_bad_set_on_the_command_line_exits_2():
    r = runner.invoke(app, ["config", "show", "--set", "voids.porosity=lots"])
    assert r.exit_code == 2 and "voids.porosity" in r.output


def test_unreachable_porosity_exits_2(tmp_path):
    r = runner.invoke(
        app,
        [
            "build-sample",
            SMALL,
            "--out",
            str(tmp_path / "o"),
            "--no-plot",
            "--set",
            "voids.max_attempts=3",
        ],
    )
    assert r.exit_code == 2 and "voids.porosity" in r.output


def test_config_reference_lists_every_section():
    r = runner.invoke(app, ["config", "reference"])
    assert r.exit_code == 0
    for key in (
        "lattice.spacing_m",
        "voids.porosity",
        "material.shear_modulus_pa",
        "loading.flyer_thickness_m",
        "voids.explicit[].diameter_m",
    ):
        assert f"`{key}`" in r.output


def test_every_help_names_a_docs_page_that_exists():
    import re

    import typer.main

    def walk(group, path):  # every command and group of the app, found, not listed
        yield path
        for name, sub in getattr(group, "commands", {}).items():  # a group (typer's own click)
            yield from walk(sub, [*path, name])

    commands = list(walk(typer.main.get_command(app), []))
    assert ["sweep-point"] in commands and ["config", "show"] in commands
    for cmd in commands:
        r = runner.invoke(app, [*cmd, "--help"])
        assert r.exit_code == 0, cmd
        pages = re.findall(r"docs/[\w-]+\.md", r.output.replace("\n  ", " "))
        assert pages, f"{cmd}: no docs page named"
        for page in pages:
            assert (ROOT / page).is_file(), f"{cmd}: {page} does not exist"

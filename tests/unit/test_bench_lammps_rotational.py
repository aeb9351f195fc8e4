"""scripts/bench_lammps.py's bpm/rotational style runs on a small lattice, breaks nothing and
counts the same bonds as bpm/spring (so their bond-updates/s compare). The run is skipped
unless the script's LAMMPS venv is already installed (the test never installs it)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import bench_lammps as bl  # noqa: E402


def _installed() -> bool:
    venv = bl.venv_dir()
    marker = venv / bl._MARKER
    if not marker.exists() or marker.read_text().strip() != bl.LAMMPS_REQUIREMENT:
        return False
    return bl._find_lmp(venv) is not None


needs_lammps = pytest.mark.skipif(not _installed(), reason="LAMMPS venv of bench_lammps absent")

COLS, ROWS = 12, 8


def test_rotational_input_uses_the_bpm_sphere_set_up():
    lines = bl._input_script(COLS, ROWS, 20, 5, "bpm/rotational").splitlines()
    for line in (
        "atom_style bpm/sphere",
        "newton on off",
        "comm_modify vel yes cutoff 1.5",
        "set type 1 mass 1.0",
        "special_bonds lj 0.0 1.0 1.0 coul 1.0 1.0 1.0",
        "bond_style bpm/rotational",
        "fix 1 mobile nve/bpm/sphere disc",
        "fix 3 all enforce2d",
    ):
        assert line in lines
    assert "mass 1 1.0" not in lines and "fix 1 mobile nve" not in lines
    coeff = next(ln for ln in lines if ln.startswith("bond_coeff")).split()
    assert len(coeff) == 2 + 12  # kr ks kt kb, 4 critical values, 4 dampings


@needs_lammps
def test_rotational_runs_breaks_nothing_and_counts_bpm_spring_bonds():
    rot = bl.lammps_rate(COLS, ROWS, steps=20, warmup=5, bond_style="bpm/rotational")
    spring = bl.lammps_rate(COLS, ROWS, steps=20, warmup=5, bond_style="bpm/spring")
    assert rot["n_particles"] == COLS * ROWS
    assert rot["n_bonds"] == spring["n_bonds"] == (3 * COLS - 2) * ROWS
    assert rot["n_bonds_end"] == rot["n_bonds"]
    assert rot["bond_updates_per_s"] > 0

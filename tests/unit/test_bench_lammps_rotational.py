"""lsmshock.lammps_bench (scripts/bench_lammps.py's library): the bpm/rotational style runs
on a small lattice, breaks nothing and counts the same bonds as bpm/spring (so their
bond-updates/s compare). The run is skipped unless the LAMMPS venv is already installed
(the test never installs it)."""

from __future__ import annotations

import pytest

from lsmshock import lammps_bench as lb

needs_lammps = pytest.mark.skipif(
    lb.installed_lmp() is None, reason="LAMMPS venv of lsmshock.lammps_bench absent"
)

COLS, ROWS = 12, 8


def test_rotational_input_uses_the_bpm_sphere_set_up():
    lines = lb.input_script(COLS, ROWS, 20, 5, "bpm/rotational").splitlines()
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
    rot = lb.lammps_rate(COLS, ROWS, steps=20, warmup=5, bond_style="bpm/rotational")
    spring = lb.lammps_rate(COLS, ROWS, steps=20, warmup=5, bond_style="bpm/spring")
    assert rot["n_particles"] == COLS * ROWS
    assert rot["n_bonds"] == spring["n_bonds"] == (3 * COLS - 2) * ROWS
    assert rot["n_bonds_end"] == rot["n_bonds"]
    assert rot["bond_updates_per_s"] > 0

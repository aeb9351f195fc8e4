"""series.csv's ``piston_force_n``, the face-stress history the docs read (docs/model.md §6):
on a dense elastic strip under a velocity piston the sample pushes back with σxx W t,
σxx = ρ c_L v_p, as long as the front has not come back from the free end."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from lsmshock.config import load_config
from lsmshock.io.outdir import prepare_dir
from lsmshock.loading import wave_speeds
from lsmshock.workflows.run import run_directory
from lsmshock.workflows.sample_dir import write_sample_dir

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_the_piston_force_is_rho_c_l_v_p_on_the_face(tmp_path, plane):
    """configs/dense_piston.toml (100 m/s, dt 0.2 x the bound) on a 200 um strip for 25 ns:
    from 2 ns, −piston_force_n / (W t) = ρ c_L v_p within 1 % on every row (measured
    within 0.07 % in plane stress, 0.31 % in plane strain, where the lattice's front
    rises more slowly), sign included (the sample pushes the piston back)."""
    cfg = load_config(
        ROOT / "configs" / "dense_piston.toml",
        ["lattice.length_m=200e-6", "lattice.width_m=5.2e-6", "run.duration_s=25e-9",
         "output.series_interval_s=0.5e-9", f"model.plane={plane}"],
    )  # fmt: skip
    out = tmp_path / "run"
    prepare_dir(out, overwrite=False)
    write_sample_dir(cfg, out, plot=False)
    assert run_directory(cfg, out, resume=False, threads=1).status == "completed"
    with (out / "series.csv").open() as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    sample = json.loads((out / "sample.json").read_text())
    c_l, _ = wave_speeds(cfg)
    assert 2 * cfg.lattice.length_m / c_l > cfg.run.duration_s  # no echo from the free end
    sigma = cfg.material.density_kg_m3 * c_l * cfg.loading.velocity_m_s
    area = sample["width_m"] * sample["thickness_m"]
    t = np.array([r["time_s"] for r in rows])
    face = np.array([-r["piston_force_n"] / area for r in rows])
    assert len(face[t > 2e-9]) > 40
    assert np.abs(face[t > 2e-9] / sigma - 1).max() < 0.01
    assert rows[-1]["broken_bonds"] == 0

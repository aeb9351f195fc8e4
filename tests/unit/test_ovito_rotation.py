"""The OVITO export and the frame pass of ``lsmshock analyze`` see the rotational law's
spin fields only where frames.h5 holds them: a seed-law run's export keeps its columns,
a rotational-law run's gains ``rotation_rad`` and ``angular_velocity_rad_s`` (the run end
to end: tests/cli/test_run_rotational.py)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from lsmshock.frames import FIELDS, SPIN
from lsmshock.io.extxyz import ExtXYZWriter, read_extxyz
from lsmshock.io.frames_h5 import FrameWriter
from lsmshock.workflows.analysis_pass import SPIN_FIELDS, spin_fields
from lsmshock.workflows.analyze import OVITO_PROPERTIES, _exporter

N = 4


def frames_file(run, fields):
    run.mkdir()
    specs = {name: field.spec for name, field in fields.items()}
    with FrameWriter(run / "frames.h5", N, specs) as w:
        zeros = {name: np.zeros(spec.frame_shape(N), spec.dtype) for name, spec in specs.items()}
        w.append(0, 0.0, zeros)
    return run


@pytest.mark.parametrize("law", ["seed", "rotational"])
def test_the_export_carries_the_spin_of_a_rotational_run_only(tmp_path, law):
    fields = dict(FIELDS) | (SPIN if law == "rotational" else {})
    run = frames_file(tmp_path / law, fields)
    names = OVITO_PROPERTIES + spin_fields(run)
    assert spin_fields(run) == (SPIN_FIELDS if law == "rotational" else [])
    rng = np.random.default_rng(1)
    spin = {name: rng.normal(0, 1e6, N).astype(np.float32) for name in spin_fields(run)}
    mf = SimpleNamespace(
        time_s=1e-9, damage=np.zeros(N), tau_max_pa=np.ones(N), labels=np.arange(N)
    )
    st = SimpleNamespace(
        sample=SimpleNamespace(grain_id=None), region=np.zeros(N, np.uint8),
        spacing_m=1e-6, width_m=4e-6,
    )  # fmt: skip
    pos = np.column_stack([np.arange(N) * 1e-6, np.zeros(N)])
    with ExtXYZWriter(tmp_path / f"{law}.extxyz", names) as w:
        _exporter(w)(mf, pos, np.zeros((N, 2)), np.zeros((N, 3)), st, spin)
    (frame,) = read_extxyz(tmp_path / f"{law}.extxyz")
    columns = [name for name, _, _ in frame["info"]["Properties"]]
    seed_columns = ["species", "pos", "region", "velo", "sigma_xx", "sigma_yy", "sigma_xy"]
    seed_columns += ["damage", "tau_max", "grain", "fragment"]
    assert columns == seed_columns + list(spin)
    for name, want in spin.items():
        np.testing.assert_allclose(frame["arrays"][name], want, rtol=1e-7, atol=0)  # %.8g

"""frames.h5 fields stored to a resolution (io/frames_h5.py quantum, frames.py resolutions):
within half the quantum of the state, multiples of it, smaller on disk, kept on resume."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from lsmshock.config import load_config
from lsmshock.frames import frame_fields
from lsmshock.io.frames_h5 import (
    FieldSpec,
    FrameWriter,
    field_specs,
    quantum_at_most,
    read_frame,
)

N = 20_000
Q_V = 2.0**-7  # the quantum of output.velocity_resolution_m_s = 0.01


def shock_like(k: int) -> np.ndarray:
    """Velocities of a front at a quarter of the particles: noisy behind, an exponential
    tail ahead (the kind of field frames hold), float64 like the state."""
    rng = np.random.default_rng(k)
    x = np.linspace(0.0, 1.0, N)
    v = 150.0 * (1 + 0.1 * rng.normal(size=N)) * np.exp(-np.maximum(x - 0.25, 0) * 80)
    return np.stack([v, 5.0 * rng.normal(size=N) * (x < 0.25)], axis=1)


def write(path, quantum: float, frames=range(3), resume: bool = False) -> None:
    fields = {"velocity_m_s": FieldSpec(2, "f4", "m/s", quantum)}
    with FrameWriter(path, N, fields, resume=resume) as w:
        for k in frames:
            w.append(k, 1e-9 * k, {"velocity_m_s": shock_like(k)})


def test_quantum_at_most():
    assert quantum_at_most(0.01) == 2.0**-7
    assert quantum_at_most(1e4) == 8192.0
    assert quantum_at_most(0.0078125) == 0.0078125  # a power of two is its own quantum
    assert quantum_at_most(0) == 0
    with pytest.raises(ValueError):
        quantum_at_most(-1.0)


def test_bad_quantum_refused():
    with pytest.raises(ValueError, match="power of two"):
        FieldSpec(2, "f4", "m/s", 0.01)
    with pytest.raises(ValueError, match="float"):
        FieldSpec(1, "u1", "1", 0.5)


def test_stored_within_half_a_quantum_as_multiples(tmp_path):
    write(tmp_path / "f.h5", Q_V)
    for k in range(3):
        _, _, arrays = read_frame(tmp_path / "f.h5", k)
        stored, exact = arrays["velocity_m_s"].astype(np.float64), shock_like(k)
        assert np.max(np.abs(stored - exact)) <= 0.5 * Q_V
        assert np.array_equal(stored / Q_V, np.round(stored / Q_V))
    assert field_specs(tmp_path / "f.h5")["velocity_m_s"].quantum == Q_V


def test_quantised_field_is_smaller_on_disk(tmp_path):
    sizes = {}
    for q in (0.0, Q_V):
        write(tmp_path / f"{q}.h5", q)
        with h5py.File(tmp_path / f"{q}.h5") as f:
            sizes[q] = f["frames/velocity_m_s"].id.get_storage_size()
    assert sizes[Q_V] < 0.7 * sizes[0.0]  # measured 0.33 on this field


def test_resume_keeps_the_files_resolution(tmp_path):
    """A file started at one quantum goes on at it (a run begun before the resolution
    keys existed resumes with plain float32 frames)."""
    path = tmp_path / "f.h5"
    write(path, 0.0, frames=range(2))
    write(path, Q_V, frames=[2], resume=True)
    _, _, arrays = read_frame(path, 2)
    assert np.array_equal(arrays["velocity_m_s"], shock_like(2).astype(np.float32))
    with pytest.raises(ValueError, match="differ"):
        with FrameWriter(path, N, {"velocity_m_s": FieldSpec(3, "f4", "m/s")}, resume=True):
            pass


def test_frame_fields_take_the_configs_resolutions(tmp_path):
    cfg = load_config(
        "configs/small.toml",
        overrides=[
            "model.law=rotational",
            "output.velocity_resolution_m_s=0.01",
            "output.stress_resolution_pa=0",
        ],
    )
    specs = {name: f.spec for name, f in frame_fields(cfg).items()}
    assert specs["velocity_m_s"].quantum == Q_V
    assert specs["stress_pa"].quantum == 0.0
    assert specs["rotation_rad"].quantum == 2.0**-20  # 1e-6 rad
    rim = 0.01 / (0.5 * cfg.lattice.spacing_m)  # ω: the velocity resolution at the rim
    assert specs["angular_velocity_rad_s"].quantum == quantum_at_most(rim)
    assert specs["position_m"].quantum == specs["damage"].quantum == 0.0

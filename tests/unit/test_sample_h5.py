"""sample.h5: a round trip keeps every array bit for bit, with units and provenance."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from conftest import small_sample

from lsmshock.io.sample_h5 import LAYOUT, read_sample, read_sample_config, write_sample


@pytest.mark.parametrize("grains", [True, False])
def test_round_trip(tmp_path, grains):
    s = small_sample(f"grains.enabled={str(grains).lower()}")
    path = tmp_path / "sample.h5"
    write_sample(path, s, "seed = 0\n", 0, {"lsmshock": "test"})
    back = read_sample(path)
    for name in s.ARRAYS:
        a, b = getattr(s, name), getattr(back, name)
        if a is None:
            assert b is None
        else:
            assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert back.content_sha256() == s.content_sha256()
    assert back.width_m == s.width_m and back.porosity == s.porosity
    assert read_sample_config(path) == "seed = 0\n"
    with h5py.File(path) as f:
        for name, (where, unit) in LAYOUT.items():
            if getattr(s, name) is not None:
                assert f[where].attrs["unit"] == unit
        assert ("particles/grain_id" in f) == grains


def test_damaged_file_is_detected(tmp_path):
    s = small_sample()
    path = tmp_path / "sample.h5"
    write_sample(path, s, "", 0, {})
    with h5py.File(path, "r+") as f:
        f["bonds/threshold_j"][0] *= 2
    with pytest.raises(ValueError, match="hash"):
        read_sample(path)

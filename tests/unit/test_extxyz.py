"""Extended XYZ export (lsmshock.io.extxyz): round trip, and the header OVITO expects.

No ASE test: ``ase.io.read`` refuses the species the CLI writes (Sample, Piston, Flyer,
Trap; KeyError 'Sample' with ase 3.30.0, as io/extxyz.py says), and a file written with
chemical symbols instead is not what a user gets. The file ``analyze`` writes is read
by an independent parser in tests/cli/test_analysis_mini.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from lsmshock.io.extxyz import REGION_NAMES, ExtXYZWriter, parse_header, read_extxyz

N = 7
BOX = (-30e-6, 150e-6, 0.0, 96e-6)


def _frame(seed):
    rng = np.random.default_rng(seed)
    pos = (rng.random((N, 2)) * [150e-6, 96e-6]).astype(np.float32)
    props = {
        "region": np.array([0, 0, 1, 2, 3, 0, 0], dtype=np.uint8),
        "velocity": rng.normal(0, 300, (N, 2)),
        "stress": rng.normal(0, 2e9, (N, 3)),
        "damage": rng.random(N),
        "grain": rng.integers(0, 50, N).astype(np.int32),
        "x0": rng.random((N, 2)) * 1e-4,
    }
    return pos, props


def _write(path, frames, **kw):
    with ExtXYZWriter(path, list(frames[0][2]), **kw) as w:
        for t, pos, props in frames:
            w.write_frame(t, pos, props, BOX)


def test_round_trip_of_two_frames(tmp_path):
    path = tmp_path / "frames.xyz"
    frames = [(0.0, *_frame(1)), (2.5e-8, *_frame(2))]
    _write(path, frames)
    back = read_extxyz(path)
    assert len(back) == 2  # a reader that stops after the first frame would give 1
    for (t, pos, props), got in zip(frames, back, strict=True):
        info, a = got["info"], got["arrays"]
        assert info["Time"] == t
        np.testing.assert_allclose(info["Lattice"], np.diag([180.0, 96.0, 1.0]))  # µm
        np.testing.assert_allclose(info["Origin"], [-30.0, 0.0, -0.5])
        assert info["pbc"] == (False, True, False)
        # positions in µm with z = 0; 8 digits keep float32 to its own precision
        np.testing.assert_allclose(a["pos"][:, :2], pos.astype(np.float64) * 1e6, rtol=1e-7)
        np.testing.assert_array_equal(a["pos"][:, 2], 0.0)
        assert list(a["species"]) == [REGION_NAMES[r] for r in props["region"]]
        np.testing.assert_array_equal(a["region"], props["region"])
        np.testing.assert_allclose(a["velo"][:, :2], props["velocity"], rtol=1e-7)
        np.testing.assert_array_equal(a["velo"][:, 2], 0.0)
        for k, name in enumerate(("sigma_xx", "sigma_yy", "sigma_xy")):
            np.testing.assert_allclose(a[name], props["stress"][:, k], rtol=1e-7)
        np.testing.assert_allclose(a["damage"], props["damage"], rtol=1e-7)
        assert a["grain"].dtype.kind == "i"
        np.testing.assert_array_equal(a["grain"], props["grain"])
        np.testing.assert_allclose(a["x0"], props["x0"], rtol=1e-7)


def test_header_is_what_ovito_parses(tmp_path):
    path = tmp_path / "one.xyz"
    pos, props = _frame(3)
    _write(path, [(1e-8, pos, props)])
    lines = path.read_text().splitlines()
    assert len(lines) == N + 2 and int(lines[0]) == N
    info = parse_header(lines[1])
    names = [p[0] for p in info["Properties"]]
    # species first, then pos (OVITO's Particle Type and Position), velo (its Velocity)
    assert names[:2] == ["species", "pos"] and "velo" in names
    assert info["Properties"][1] == ("pos", "R", 3)
    assert ("velo", "R", 3) in info["Properties"] and ("x0", "R", 2) in info["Properties"]
    # the Properties columns add up to the number of fields on every particle line: a
    # mismatch (e.g. velo declared 3 but written 2) makes OVITO refuse the file
    width = sum(c for _, _, c in info["Properties"])
    assert width == 1 + 3 + 1 + 3 + 3 + 1 + 1 + 2
    assert all(len(line.split()) == width for line in lines[2:])
    assert 'pbc="F T F"' in lines[1] and "units=" in lines[1]
    assert "Time=1e-08" in lines[1]


def test_frames_must_carry_the_declared_properties(tmp_path):
    pos, props = _frame(4)
    with ExtXYZWriter(tmp_path / "bad.xyz", list(props)) as w:
        with pytest.raises(ValueError, match="missing \\['damage'\\]"):
            w.write_frame(0.0, pos, {k: v for k, v in props.items() if k != "damage"}, BOX)
        with pytest.raises(ValueError, match="'damage' has shape"):
            w.write_frame(0.0, pos, {**props, "damage": props["damage"][:-1]}, BOX)
    with pytest.raises(ValueError, match="not allowed"):
        ExtXYZWriter(tmp_path / "bad2.xyz", ["pos"])

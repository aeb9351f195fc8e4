"""frames.h5 and its XDMF sidecar: round trip, crash safety, resume, streaming, XDMF addressing."""

from __future__ import annotations

import inspect
import os
import signal
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from lsmshock.io.frames_h5 import (
    CHUNK_BYTES,
    FieldSpec,
    FrameWriter,
    field_specs,
    frame_count,
    frame_times,
    iter_frames,
    read_frame,
)
from lsmshock.io.xdmf import write_xdmf

N = 7
FIELDS = {
    "position_m": FieldSpec(2, "float32", "m"),
    "velocity_m_per_s": FieldSpec(2, "float32", "m/s"),
    "stress_pa": FieldSpec(3, "float32", "Pa"),
    "energy_j": FieldSpec(1, "float32", "J"),
    "flags": FieldSpec(1, "uint8", "1"),
}


def make_frame(k: int, n: int = N) -> tuple[int, float, dict[str, np.ndarray]]:
    """Deterministic frame k: float64 input (so the cast to float32 matters), mask bits."""
    rng = np.random.default_rng(k)
    arrays = {
        "position_m": rng.normal(size=(n, 2)) * 1e-6 + k,
        "velocity_m_per_s": rng.normal(size=(n, 2)) * 300.0,
        "stress_pa": rng.normal(size=(n, 3)) * 1e9,
        "energy_j": rng.random(n) * 1e-18,
        "flags": (np.arange(n) * (k + 1)) % 256,
    }
    return 10 * k + 3, 1e-9 * k + 1 / 3 * 1e-10, arrays


def write(path, frames, resume: bool = False, n: int = N) -> None:
    with FrameWriter(path, n, FIELDS, attrs={"seed": 5}, resume=resume) as w:
        for k in frames:
            w.append(*make_frame(k, n))


def grow_partial_frame(path) -> None:
    """What a crash in the middle of an append leaves: datasets one frame longer, n_frames not."""
    with h5py.File(path, "r+") as f:
        for ds in f["frames"].values():
            ds.resize(ds.shape[0] + 1, axis=0)
            ds[-1] = 99


def assert_same_file(a, b) -> None:
    with h5py.File(a) as fa, h5py.File(b) as fb:
        assert dict(fa.attrs) == dict(fb.attrs)
        assert list(fa["frames"]) == list(fb["frames"])
        for name, ds in fa["frames"].items():
            other = fb["frames"][name]
            assert ds.dtype == other.dtype and ds.attrs["unit"] == other.attrs["unit"]
            assert np.array_equal(ds[()], other[()]), name


def test_round_trip(tmp_path):
    path = tmp_path / "frames.h5"
    write(path, range(4))
    assert frame_count(path) == 4
    steps, times = frame_times(path)
    for k, (step, time_s, arrays) in enumerate(iter_frames(path)):
        want_step, want_time, want = make_frame(k)
        assert (step, time_s) == (want_step, want_time) == (steps[k], times[k])
        for name, spec in FIELDS.items():
            assert arrays[name].dtype == spec.dtype
            assert np.array_equal(arrays[name], want[name].astype(spec.dtype)), name
        assert np.array_equal(arrays["flags"], want["flags"])  # bitmasks exact
        step2, time2, again = read_frame(path, k)
        assert (step2, time2) == (step, time_s)
        assert all(np.array_equal(again[name], arrays[name]) for name in FIELDS)
    assert read_frame(path, -1)[0] == make_frame(3)[0]
    assert field_specs(path) == FIELDS
    with h5py.File(path) as f:
        assert f.attrs["format"] == "lsmshock.frames" and f.attrs["format_version"] == 1
        assert f.attrs["n_particles"] == N and f.attrs["seed"] == 5
        for ds in f["frames"].values():
            assert ds.maxshape[0] is None and "unit" in ds.attrs
        ds = f["frames/stress_pa"]
        assert ds.shape == (4, N, 3) and ds.chunks == (1, N, 1)  # one component a chunk
        assert f["frames/energy_j"].chunks == (1, N)
        assert ds.compression == "gzip" and ds.compression_opts == 1 and ds.shuffle
        assert f["frames/time_s"].attrs["unit"] == "s"


def test_large_frames_are_split_into_chunks(tmp_path):
    n = CHUNK_BYTES // 8 * 3  # one float32 vector frame is 3 * CHUNK_BYTES
    with FrameWriter(tmp_path / "big.h5", n, {"position_m": FieldSpec(2)}) as w:
        w.append(0, 0.0, {"position_m": np.zeros((n, 2))})
    with h5py.File(tmp_path / "big.h5") as f:
        chunks = f["frames/position_m"].chunks
    assert chunks[0] == 1 and np.prod(chunks) * 4 <= CHUNK_BYTES and chunks[1] < n


@pytest.mark.parametrize("chunking", ["component", "interleaved"])
def test_both_chunkings_hold_the_same_values_and_a_resume_keeps_its_own(tmp_path, chunking):
    """The chunking is a layout on disk only: what a reader gets is the same; a resumed file
    goes on in the chunks it was made with, whatever the writer that resumes it asks."""
    path = tmp_path / f"{chunking}.h5"
    with FrameWriter(path, N, FIELDS, attrs={"seed": 5}, chunking=chunking) as w:
        w.append(*make_frame(0))
    other = "interleaved" if chunking == "component" else "component"
    with FrameWriter(path, N, FIELDS, resume=True, chunking=other) as w:
        w.append(*make_frame(1))
    write(tmp_path / "reference.h5", range(2))
    assert_same_file(path, tmp_path / "reference.h5")
    with h5py.File(path) as f:
        per_particle = 3 if chunking == "interleaved" else 1
        assert f["frames/stress_pa"].chunks == (1, N, per_particle)
    with pytest.raises(ValueError, match="chunking"):
        FrameWriter(tmp_path / "bad.h5", N, FIELDS, chunking="rows")
    assert not (tmp_path / "bad.h5").exists()


def test_component_chunks_deflate_a_lattice_better_than_interleaved_ones(tmp_path):
    """Positions of a strained triangular lattice row by row (x steps by l along a row, y
    by a row's height): x beside x and y beside y compress, interleaved pairs less so."""
    rows, cols, l = 60, 200, 1e-6
    j, i = np.divmod(np.arange(rows * cols), cols)
    x0 = np.stack([(i + 0.5 * (j % 2)) * l, j * l * np.sqrt(3) / 2], axis=1)
    u = np.random.default_rng(3).normal(scale=1e-9, size=x0.shape) + 1e-3 * x0
    sizes = {}
    for chunking in ("component", "interleaved"):
        path = tmp_path / f"{chunking}.h5"
        with FrameWriter(path, len(x0), {"position_m": FieldSpec(2)}, chunking=chunking) as w:
            w.append(0, 0.0, {"position_m": x0 + u})
        with h5py.File(path) as f:
            sizes[chunking] = f["frames/position_m"].id.get_storage_size()
    assert sizes["component"] < 0.9 * sizes["interleaved"]


def test_n_frames_counts_complete_frames(tmp_path):
    path = tmp_path / "frames.h5"
    with FrameWriter(path, N, FIELDS) as w:
        assert w.n_frames == 0 and frame_count(path) == 0
        for k in range(3):
            w.append(*make_frame(k))
            assert w.n_frames == k + 1 and frame_count(path) == k + 1  # readable while open
    grow_partial_frame(path)
    assert frame_count(path) == 3
    assert len(list(iter_frames(path))) == 3
    assert len(frame_times(path)[0]) == 3
    with pytest.raises(IndexError):
        read_frame(path, 3)


def test_append_writes_n_frames_last_then_flushes(tmp_path, monkeypatch):
    events = []
    set_data, set_attr, flush = (
        h5py.Dataset.__setitem__,
        h5py.AttributeManager.__setitem__,
        h5py.File.flush,
    )

    def on_data(self, key, value):
        events.append(("data", self.name))
        set_data(self, key, value)

    def on_attr(self, name, value):
        events.append(("attr", name))
        set_attr(self, name, value)

    def on_flush(self):
        events.append(("flush", None))
        flush(self)

    with FrameWriter(tmp_path / "frames.h5", N, FIELDS) as w:
        monkeypatch.setattr(h5py.Dataset, "__setitem__", on_data)
        monkeypatch.setattr(h5py.AttributeManager, "__setitem__", on_attr)
        monkeypatch.setattr(h5py.File, "flush", on_flush)
        w.append(*make_frame(0))
    written = {name.rsplit("/", 1)[1] for kind, name in events if kind == "data"}
    assert written == {*FIELDS, "time_s", "step"}
    assert events[-2:] == [("attr", "n_frames"), ("flush", None)]
    assert events.count(("attr", "n_frames")) == 1


def test_resume_drops_partial_frame_and_continues(tmp_path):
    ref, path = tmp_path / "ref.h5", tmp_path / "frames.h5"
    write(ref, range(5))
    write(path, range(2))
    grow_partial_frame(path)
    with FrameWriter(path, N, FIELDS, attrs={"seed": 5}, resume=True) as w:
        assert w.n_frames == 2
        with h5py.File(path) as f:
            assert {ds.shape[0] for ds in f["frames"].values()} == {2}
        for k in range(2, 5):
            w.append(*make_frame(k))
    assert_same_file(path, ref)


def test_resume_checks_layout(tmp_path):
    path = tmp_path / "frames.h5"
    write(path, range(1))
    with pytest.raises(ValueError, match="particles"):
        FrameWriter(path, N + 1, FIELDS, resume=True)
    with pytest.raises(ValueError, match="fields"):
        FrameWriter(path, N, {**FIELDS, "flags": FieldSpec(1, "f4", "1")}, resume=True)
    assert frame_count(path) == 1


CHILD = """
import sys
sys.path.insert(0, {tests!r})
from test_frames_h5 import FIELDS, N_BIG, make_frame
from lsmshock.io.frames_h5 import FrameWriter
with FrameWriter({path!r}, N_BIG, FIELDS, attrs={{"seed": 5}}) as w:
    k = 0
    while True:
        w.append(*make_frame(k, N_BIG))
        print(k, flush=True)
        k += 1
"""
N_BIG = 50_000


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs kill -9")
def test_kill_9_mid_append_then_resume(tmp_path):
    path, ref = tmp_path / "frames.h5", tmp_path / "ref.h5"
    code = textwrap.dedent(CHILD).format(tests=os.path.dirname(__file__), path=str(path))
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        for _ in range(3):
            assert child.stdout.readline(), "child died"
    finally:
        child.send_signal(signal.SIGKILL)  # most likely in the middle of the next append
        child.wait()
        child.stdout.close()
    done = frame_count(path)
    assert done >= 3
    for k, (step, _, arrays) in enumerate(iter_frames(path)):
        assert step == make_frame(k)[0]
        assert np.array_equal(
            arrays["stress_pa"], make_frame(k, N_BIG)[2]["stress_pa"].astype("f4")
        )
    write(path, range(done, done + 2), resume=True, n=N_BIG)
    write(ref, range(done + 2), n=N_BIG)
    assert_same_file(path, ref)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda a: a.pop("energy_j"), "energy_j"),
        (lambda a: a.update(extra=np.zeros(N)), "extra"),
        (lambda a: a.update(stress_pa=np.zeros((N, 2))), "stress_pa"),
        (lambda a: a.update(energy_j=np.zeros((N, 1))), "energy_j"),
        (lambda a: a.update(position_m=np.zeros((N + 1, 2))), "position_m"),
        (lambda a: a.update(flags=np.full(N, 256)), "flags"),
        (lambda a: a.update(flags=np.full(N, 0.5)), "flags"),
    ],
)
def test_bad_frames_raise_naming_the_field(tmp_path, change, match):
    path = tmp_path / "frames.h5"
    with FrameWriter(path, N, FIELDS) as w:
        w.append(*make_frame(0))
        step, time_s, arrays = make_frame(1)
        change(arrays)
        with pytest.raises(ValueError, match=match):
            w.append(step, time_s, arrays)
        assert w.n_frames == 1
    with h5py.File(path) as f:  # a refused frame leaves nothing behind
        assert {ds.shape[0] for ds in f["frames"].values()} == {1}


def test_bad_specs_and_attrs(tmp_path):
    with pytest.raises(ValueError):
        FieldSpec(0)
    with pytest.raises(ValueError):
        FieldSpec(1, "complex64")
    with pytest.raises(ValueError, match="n_frames"):
        FrameWriter(tmp_path / "unused.h5", N, FIELDS, attrs={"n_frames": 3})
    with pytest.raises(ValueError, match="time_s"):
        FrameWriter(tmp_path / "unused.h5", N, {"time_s": FieldSpec(1)})


def test_iter_frames_streams(tmp_path, monkeypatch):
    path = tmp_path / "frames.h5"
    write(path, range(6))
    reads = []
    original = h5py.Dataset.__getitem__

    def spy(self, key, *args, **kwargs):
        reads.append((self.name, key))
        return original(self, key, *args, **kwargs)

    monkeypatch.setattr(h5py.Dataset, "__getitem__", spy)
    frames = iter_frames(path, fields=["energy_j", "flags"])
    assert inspect.isgenerator(frames) and reads == []
    step, _, arrays = next(frames)
    assert step == make_frame(0)[0] and set(arrays) == {"energy_j", "flags"}
    assert next(frames)[0] == make_frame(1)[0]
    frames.close()  # 2 of 6 frames read
    field_reads = [key for name, key in reads if not name.endswith(("step", "time_s"))]
    assert field_reads == [0, 0, 1, 1]  # one frame index per read, never a slice
    with pytest.raises(KeyError, match="nope"):
        next(iter_frames(path, fields=["nope"]))


def _slab(item: ET.Element, tmp_path) -> np.ndarray:
    """Evaluate a HyperSlab DataItem against the HDF5 file it names."""
    assert item.get("ItemType") == "HyperSlab"
    select, heavy = item.findall("DataItem")
    rank = len(heavy.get("Dimensions").split())
    assert select.get("Dimensions") == f"3 {rank}"
    start, stride, count = np.array(select.text.split(), int).reshape(3, rank)
    file_name, where = heavy.text.split(":")
    index = tuple(slice(a, a + s * c, s) for a, s, c in zip(start, stride, count, strict=True))
    with h5py.File(tmp_path / file_name) as f:
        return f[where][index].reshape([int(d) for d in item.get("Dimensions").split()])


def test_xdmf_addresses_each_frame(tmp_path):
    path, xdmf = tmp_path / "frames.h5", tmp_path / "frames.xdmf"
    with FrameWriter(path, N, FIELDS) as w:
        for k in range(3):
            w.append(*make_frame(k))
            write_xdmf(path, xdmf)  # while the writer holds the file open
    grow_partial_frame(path)
    write_xdmf(path, xdmf)
    assert sorted(os.listdir(tmp_path)) == ["frames.h5", "frames.xdmf"]  # no temp file left
    root = ET.parse(xdmf).getroot()
    assert root.tag == "Xdmf" and root.get("Version") == "2.0"
    (collection,) = root.find("Domain").findall("Grid")
    assert collection.get("CollectionType") == "Temporal"
    grids = collection.findall("Grid")
    assert len(grids) == 3
    with h5py.File(path) as f:
        for heavy in root.iter("DataItem"):
            if heavy.get("Format") == "HDF":
                file_name, where = heavy.text.split(":")
                assert file_name == "frames.h5"
                ds = f[where]
                assert heavy.get("Dimensions") == " ".join(map(str, ds.shape))
                assert int(heavy.get("Precision")) == ds.dtype.itemsize
    for k, grid in enumerate(grids):
        step, time_s, arrays = read_frame(path, k)
        assert grid.get("GridType") == "Uniform"
        assert float(grid.find("Time").get("Value")) == time_s
        topology = grid.find("Topology")
        assert topology.get("TopologyType") == "Polyvertex"
        assert topology.get("NumberOfElements") == str(N)
        geometry = grid.find("Geometry")
        assert geometry.get("GeometryType") == "XY"
        assert np.array_equal(_slab(geometry.find("DataItem"), tmp_path), arrays["position_m"])
        attrs = {a.get("Name"): a for a in grid.findall("Attribute")}
        expect = {
            "velocity_m_per_s": ("Vector", arrays["velocity_m_per_s"]),
            "stress_pa_xx": ("Scalar", arrays["stress_pa"][:, 0]),
            "stress_pa_yy": ("Scalar", arrays["stress_pa"][:, 1]),
            "stress_pa_xy": ("Scalar", arrays["stress_pa"][:, 2]),
            "energy_j": ("Scalar", arrays["energy_j"]),
            "flags": ("Scalar", arrays["flags"]),
        }
        assert set(attrs) == set(expect)
        for name, (kind, want) in expect.items():
            assert attrs[name].get("AttributeType") == kind and attrs[name].get("Center") == "Node"
            assert np.array_equal(_slab(attrs[name].find("DataItem"), tmp_path), want), name


def test_xdmf_path_is_relative_and_needs_positions(tmp_path):
    (tmp_path / "run").mkdir()
    path = tmp_path / "run" / "frames.h5"
    write(path, range(1))
    write_xdmf(path, tmp_path / "index.xdmf")
    items = ET.parse(tmp_path / "index.xdmf").iter("DataItem")
    heavy = next(d for d in items if d.get("Format") == "HDF")
    assert heavy.text.startswith("run/frames.h5:/frames/")
    with FrameWriter(tmp_path / "nopos.h5", N, {"energy_j": FieldSpec(1)}) as w:
        w.append(0, 0.0, {"energy_j": np.zeros(N)})
    with pytest.raises(ValueError, match="position_m"):
        write_xdmf(tmp_path / "nopos.h5", tmp_path / "nopos.xdmf")


def test_paraview_xdmf_reader_reads_it(tmp_path):
    """ParaView's "XDMF Reader" is VTK's vtkXdmfReader; runs only where the vtk wheel is."""
    xdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as sddp

    path = tmp_path / "frames.h5"
    write(path, range(3))
    write_xdmf(path, tmp_path / "frames.xdmf")
    reader = xdmf2.vtkXdmfReader()
    reader.SetFileName(str(tmp_path / "frames.xdmf"))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(sddp.TIME_STEPS())
    assert list(times) == list(frame_times(path)[1])
    for k, t in enumerate(times):
        reader.UpdateTimeStep(t)
        grid = reader.GetOutputDataObject(0)
        _, _, arrays = read_frame(path, k)
        points = vtk_to_numpy(grid.GetPoints().GetData())
        assert np.array_equal(points[:, :2], arrays["position_m"]) and not points[:, 2].any()
        data = grid.GetPointData()
        velocity = vtk_to_numpy(data.GetArray("velocity_m_per_s"))
        assert velocity.shape == (N, 3) and not velocity[:, 2].any()
        assert np.array_equal(velocity[:, :2], arrays["velocity_m_per_s"])
        assert data.GetVectors().GetName() == "velocity_m_per_s"
        xy = vtk_to_numpy(data.GetArray("stress_pa_xy"))
        assert np.array_equal(xy, arrays["stress_pa"][:, 2])
        assert np.array_equal(vtk_to_numpy(data.GetArray("flags")), arrays["flags"])


def test_truncate_keeps_the_first_frames(tmp_path):
    path = tmp_path / "frames.h5"
    write(path, range(5))
    with FrameWriter(path, N, FIELDS, resume=True) as w:
        w.truncate(2)
        with pytest.raises(ValueError):
            w.truncate(3)
    assert frame_count(path) == 2
    assert [s for s, _, _ in iter_frames(path)] == [make_frame(k, N)[0] for k in (0, 1)]

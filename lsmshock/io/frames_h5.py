"""``frames.h5``: per-particle snapshots of a run, appended one frame at a time.

Layout (format ``lsmshock.frames`` version 1; every dataset has a ``unit`` attribute)::

    /frames/<field> (F, n) or (F, n, c)   one per declared field, in its FieldSpec's disk dtype
                                          (f4 physical fields, u1 bitmasks); c = 2: a vector
                                          (x, y); c = 3: a 2-D symmetric tensor (xx, yy, xy)
    /frames/time_s (F,) f8   step (F,) i8
    attrs: format, format_version, n_particles, n_frames, and the writer's extra attrs.

Every dataset grows along the frame axis (maxshape None), one frame per chunk, gzip level 1
+ shuffle. A chunk holds ONE component of a vector or tensor field (chunk shape
(1, rows, 1), rows such that a chunk holds at most CHUNK_BYTES): x beside x and y beside y
deflate far better than the interleaved (x, y) pairs (positions 0.65 of the bytes,
docs/performance.md, "Output size"). The layout on disk is only the chunking; readers see
the same (F, n, c) datasets (files written before 2026-12-24 chunk the components together,
``chunking="interleaved"``, and read the same).

A field may be stored to a resolution: its FieldSpec's ``quantum`` q (a power of two, in
the field's unit; the dataset's ``quantum`` attribute, 0 for none) rounds every value to
the nearest multiple of q before the cast to the disk dtype, so the stored value is
within q / 2 of the state's (or float32's own rounding, where that is coarser). The low
mantissa bits it clears compress: velocities, stresses and rotations, whose float32
mantissas are noise to gzip, take 0.40-0.64 of their plain bytes at a 10 kPa stress
resolution and less at the default 1 MPa (docs/performance.md, "Output size").
Readers see plain float32 values; nothing needs decoding.

``n_frames`` counts the COMPLETE frames: an append writes it last and then flushes, so a
process killed after any append leaves a readable file whose first ``n_frames`` frames are
whole.  A dataset may hold one frame more (the frame being written when the process died);
readers ignore it and ``FrameWriter(..., resume=True)`` cuts it off.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

FORMAT, FORMAT_VERSION = "lsmshock.frames", 1
GROUP = "frames"
CHUNK_BYTES = 2 * 1024 * 1024
#: per-frame scalars: name -> (dtype, unit)
FRAME_SCALARS = {"time_s": (np.dtype("f8"), "s"), "step": (np.dtype("i8"), "1")}
DISK_DTYPES = tuple(np.dtype(t) for t in ("f4", "f8", "u1", "i1", "i4", "u4", "i8"))
RESERVED_ATTRS = frozenset({"format", "format_version", "n_particles", "n_frames"})

Frame = tuple[int, float, dict[str, np.ndarray]]


@dataclass(frozen=True)
class FieldSpec:
    """One per-particle field: 1 (scalar), 2 (vector x, y), 3 (tensor xx, yy, xy) values, or
    more (e.g. the 6 x 2 slot forces; such fields are left out of the XDMF)."""

    components: int
    dtype: np.dtype | str = "f4"
    unit: str = "1"
    quantum: float = 0.0  # stored to multiples of this (a power of two, in unit); 0: as is

    def __post_init__(self) -> None:
        if self.components < 1:
            raise ValueError(f"components must be at least 1, not {self.components}")
        dtype = np.dtype(self.dtype)
        if dtype not in DISK_DTYPES:
            raise ValueError(f"disk dtype {dtype} not one of {[str(d) for d in DISK_DTYPES]}")
        object.__setattr__(self, "dtype", dtype)
        q = float(self.quantum)
        if q < 0 or not math.isfinite(q) or (q > 0 and math.frexp(q)[0] != 0.5):
            raise ValueError(f"quantum must be 0 or a power of two, not {self.quantum!r}")
        if q > 0 and dtype.kind != "f":
            raise ValueError(f"a quantum needs a float disk dtype, not {dtype}")
        object.__setattr__(self, "quantum", q)

    def stored(self) -> FieldSpec:
        """The spec without its quantum (what a file's layout must match on resume)."""
        return FieldSpec(self.components, self.dtype, self.unit)

    def frame_shape(self, n: int) -> tuple[int, ...]:
        return (n,) if self.components == 1 else (n, self.components)


CHUNKINGS = ("component", "interleaved")


def _storage(n: int, spec: FieldSpec, chunking: str = "component") -> dict:
    """One frame per chunk, at most CHUNK_BYTES; gzip 1 + shuffle. ``chunking``:
    "component" (one component per chunk) or "interleaved" (all of a particle's
    components in one chunk, the layout before 2026-12-24; FrameWriter checks it)."""
    together = spec.components if chunking == "interleaved" else 1
    rows = max(1, min(n, CHUNK_BYTES // (together * spec.dtype.itemsize)))
    chunks = (1, rows) if spec.components == 1 else (1, rows, together)
    return {"chunks": chunks, "compression": "gzip", "compression_opts": 1, "shuffle": True}


def quantum_at_most(resolution: float) -> float:
    """The largest power of two ≤ ``resolution`` (0 for 0): the quantum that keeps a field
    within half the asked resolution."""
    if resolution < 0 or not math.isfinite(resolution):
        raise ValueError(f"a resolution must be finite and >= 0, not {resolution!r}")
    return 0.0 if resolution == 0 else 2.0 ** math.floor(math.log2(resolution))


def quantize(a: np.ndarray, q: float) -> np.ndarray:
    """``a`` rounded to the nearest multiple of ``q`` (float64; ``q`` a power of two, so
    the multiples are exact), or ``a`` itself for q = 0."""
    if q == 0:
        return a
    return np.round(np.asarray(a, np.float64) / q) * q


def _cast(name: str, a: np.ndarray, dtype: np.dtype) -> np.ndarray:
    if a.dtype.kind not in "biuf":
        raise ValueError(f"field {name!r}: cannot store {a.dtype} values")
    if dtype.kind in "iu" and a.size:
        info = np.iinfo(dtype)
        if a.dtype.kind == "f" or a.min() < info.min or a.max() > info.max:
            raise ValueError(f"field {name!r}: values that {dtype} does not hold exactly")
    return a.astype(dtype, copy=False)


def open_frames(path: str | Path, mode: str = "r") -> h5py.File:
    """Open a frames file, checking its format (and that this code can read its version).

    Read-only opens skip HDF5's file lock, so a run that is still writing can be read: the
    writer flushes after every frame and counts a frame in ``n_frames`` only once it is
    whole, so a reader sees the frames complete when it opened the file."""
    if mode == "r":
        try:
            f = h5py.File(path, mode, locking=False)
        except OSError:  # open in this process already (the writer), with its lock flags
            f = h5py.File(path, mode)
    else:
        f = h5py.File(path, mode)
    if f.attrs.get("format") != FORMAT or int(f.attrs["format_version"]) > FORMAT_VERSION:
        f.close()
        raise ValueError(f"{path}: not an lsmshock frames file of version <= {FORMAT_VERSION}")
    return f


def specs_of(f: h5py.File) -> dict[str, FieldSpec]:
    """The fields of an open frames file, in file order."""
    out = {}
    for name, ds in f[GROUP].items():
        if name not in FRAME_SCALARS:
            components = 1 if ds.ndim == 2 else ds.shape[2]
            quantum = float(ds.attrs.get("quantum", 0.0))
            out[name] = FieldSpec(components, ds.dtype, str(ds.attrs["unit"]), quantum)
    return out


class FrameWriter:
    """Append frames to ``path``; ``resume=True`` continues an existing file (in the
    chunking it was made with). ``chunking``: see ``_storage``; benchmarks compare the two."""

    def __init__(
        self,
        path: str | Path,
        n_particles: int,
        fields: dict[str, FieldSpec],
        attrs: dict | None = None,
        resume: bool = False,
        chunking: str = "component",
    ) -> None:
        self.path, self.n_particles, self.fields = Path(path), int(n_particles), dict(fields)
        if chunking not in CHUNKINGS:
            raise ValueError(f"chunking must be one of {CHUNKINGS}, not {chunking!r}")
        self.chunking = chunking
        extra = dict(attrs or {})
        if self.n_particles < 1:
            raise ValueError("n_particles must be at least 1")
        for name in self.fields:
            if not name or "/" in name or name in FRAME_SCALARS:
                raise ValueError(f"bad field name {name!r}")
        if RESERVED_ATTRS & extra.keys():
            raise ValueError(f"attrs may not set {sorted(RESERVED_ATTRS & extra.keys())}")
        self._file = open_frames(path, "r+") if resume else h5py.File(path, "w", track_order=True)
        try:
            self._n = self._truncate() if resume else self._create()
            for key, value in extra.items():
                self._file.attrs[key] = value
            self._file.flush()
        except BaseException:
            self._file.close()
            raise

    def _create(self) -> int:
        f, n = self._file, self.n_particles
        f.attrs.update(format=FORMAT, format_version=FORMAT_VERSION, n_particles=n, n_frames=0)
        g = f.create_group(GROUP, track_order=True)
        for name, spec in self.fields.items():
            shape = spec.frame_shape(n)
            ds = g.create_dataset(
                name,
                (0, *shape),
                spec.dtype,
                maxshape=(None, *shape),
                **_storage(n, spec, self.chunking),
            )
            ds.attrs["unit"] = spec.unit
            ds.attrs["quantum"] = spec.quantum
        for name, (dtype, unit) in FRAME_SCALARS.items():
            ds = g.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dtype, chunks=(1024,))
            ds.attrs["unit"] = unit
        return 0

    def _truncate(self) -> int:
        f = self._file
        if (held := int(f.attrs["n_particles"])) != self.n_particles:
            raise ValueError(f"{self.path}: holds {held} particles, not {self.n_particles}")
        on_disk = specs_of(f)
        layout = {name: spec.stored() for name, spec in self.fields.items()}
        if {name: spec.stored() for name, spec in on_disk.items()} != layout:
            raise ValueError(f"{self.path}: fields {on_disk} differ from {self.fields}")
        self.fields = on_disk  # a resumed file keeps the resolution it was started with
        n = int(f.attrs["n_frames"])
        for ds in f[GROUP].values():
            if ds.shape[0] < n:
                raise ValueError(f"{self.path}: {ds.name} is shorter than n_frames = {n}")
            ds.resize(n, axis=0)
        return n

    @property
    def n_frames(self) -> int:
        return self._n

    def truncate(self, n: int) -> None:
        """Keep only the first ``n`` frames (a resume from an older checkpoint)."""
        if not 0 <= n <= self._n:
            raise ValueError(f"{self.path}: cannot keep {n} of {self._n} frames")
        self._file.attrs["n_frames"] = n
        for ds in self._file[GROUP].values():
            ds.resize(n, axis=0)
        self._file.flush()
        self._n = n

    def append(self, step: int, time_s: float, arrays: dict[str, np.ndarray]) -> None:
        """Write one frame; the file on disk counts it only once it is whole."""
        missing, extra = self.fields.keys() - arrays.keys(), arrays.keys() - self.fields.keys()
        if missing or extra:
            raise ValueError(f"frame fields: missing {sorted(missing)}, unknown {sorted(extra)}")
        data = {}
        for name, spec in self.fields.items():
            a = np.asarray(arrays[name])
            if a.shape != (want := spec.frame_shape(self.n_particles)):
                raise ValueError(f"field {name!r}: shape {a.shape}, expected {want}")
            data[name] = _cast(name, quantize(a, spec.quantum), spec.dtype)
        data["time_s"], data["step"] = float(time_s), int(step)
        k, g = self._n, self._file[GROUP]
        for name, value in data.items():
            ds = g[name]
            ds.resize(k + 1, axis=0)
            ds[k] = value
        self._file.attrs["n_frames"] = k + 1
        self._file.flush()
        self._n = k + 1

    def close(self) -> None:
        if self._file:
            self._file.close()

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def frame_count(path: str | Path) -> int:
    """The number of complete frames in ``path``."""
    with open_frames(path) as f:
        return int(f.attrs["n_frames"])


def field_specs(path: str | Path) -> dict[str, FieldSpec]:
    """The fields declared in ``path``, in file order."""
    with open_frames(path) as f:
        return specs_of(f)


def _frame(f: h5py.File, k: int, names: list[str]) -> Frame:
    g = f[GROUP]
    return int(g["step"][k]), float(g["time_s"][k]), {name: g[name][k] for name in names}


def _names(f: h5py.File, fields: list[str] | None) -> list[str]:
    known = list(specs_of(f))
    unknown = sorted(set(fields or ()) - set(known))
    if unknown:
        raise KeyError(f"{f.filename}: no field(s) {unknown}; it holds {known}")
    return known if fields is None else list(fields)


def read_frame(path: str | Path, k: int, fields: list[str] | None = None) -> Frame:
    """Frame ``k`` (negative counts from the end) as ``(step, time_s, {field: array})``."""
    with open_frames(path) as f:
        n = int(f.attrs["n_frames"])
        if not -n <= k < n:
            raise IndexError(f"{path}: no frame {k}; it holds {n} complete frames")
        return _frame(f, k % n, _names(f, fields))


def iter_frames(path: str | Path, fields: list[str] | None = None) -> Iterator[Frame]:
    """Yield the complete frames one at a time (only one frame is in memory at once)."""
    with open_frames(path) as f:
        names = _names(f, fields)
        for k in range(int(f.attrs["n_frames"])):
            yield _frame(f, k, names)


def frame_times(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``(steps, times_s)`` of the complete frames."""
    with open_frames(path) as f:
        n = int(f.attrs["n_frames"])
        return f[GROUP]["step"][:n], f[GROUP]["time_s"][:n]

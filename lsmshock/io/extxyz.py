"""Extended XYZ export of frames, for OVITO (which cannot read lsmshock's HDF5).

Not for ASE: ``ase.io.read`` takes ``species`` for chemical symbols and refuses
"Sample", "Piston", ... (KeyError); the tests read the file with an independent
parser instead (tests/cli/test_analysis_mini.py).

A file holds one frame after another (OVITO reads a multi-frame file as a trajectory).
Each frame is the particle count, a comment line of key=value pairs, and a line per
particle::

    3
    Lattice="150 0 0 0 96 0 0 0 1" Origin="-30 0 -0.5" Properties=species:S:1:pos:R:3:...
        Time=2e-08 pbc="F T F" units="pos:um,Lattice:um,Origin:um,velo:m/s,sigma:Pa,Time:s"
    Sample 12.5 3.25 0 ...

Units: positions, Lattice and Origin in MICROMETRES (so a 1 µm lattice looks right at
OVITO's default particle radius of 0.5), everything else SI (velocity m/s, stress Pa,
Time s); the ``units`` key says so. Positions are 2-D, written with z = 0 in a cell of
thickness ``thickness_um`` centred on z = 0; the cell is periodic in y only.

Columns (``Properties``, name:type:ncols with R real, I integer, S string), in the order
of ``properties`` given to the writer, with these names treated specially:

- ``region`` (n,) int: ``species:S:1`` (Sample, Piston, Flyer, Trap: OVITO's particle
  types; not element symbols, which OVITO would give ångström radii and element colours)
  and ``region:I:1``;
- ``velocity`` (n, 2) m/s: ``velo:R:3`` with vz = 0 (OVITO's Velocity);
- ``stress`` (n, 3) Pa as (xx, yy, xy): ``sigma_xx:R:1:sigma_yy:R:1:sigma_xy:R:1``;
- any other name: (n,) or (n, c), I for integer and boolean arrays, R otherwise.

Speed: each chunk of rows is formatted by one ``%`` on a row format repeated over the
chunk (C-level formatting, no Python loop per particle).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType

import numpy as np

UM = 1e6  # metres -> micrometres
REGION_NAMES = ("Sample", "Piston", "Flyer", "Trap")  # regions 0, 1, 2, 3
UNITS = "pos:um,Lattice:um,Origin:um,velo:m/s,sigma:Pa,Time:s"
CHUNK_ROWS = 65536
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_RESERVED = frozenset({"pos", "species", "velo", "sigma_xx", "sigma_yy", "sigma_xy"})


class ExtXYZWriter:
    """Write frames to an extended XYZ file: ``with ExtXYZWriter(path, names) as w:
    w.write_frame(t, position, props, box)``; every frame must carry the same ``properties``.

    ``digits``: significant digits of real columns (8 keeps a float32 position to ~1e-8
    relative). ``region_names``: species name of each region number.
    """

    def __init__(
        self,
        path: str | Path,
        properties: Sequence[str],
        *,
        digits: int = 8,
        thickness_um: float = 1.0,
        region_names: Sequence[str] = REGION_NAMES,
    ):
        self.properties = list(properties)
        for name in self.properties:
            if not _NAME.match(name) or name in _RESERVED:
                raise ValueError(f"property name {name!r} is not allowed in extxyz")
        if len(set(self.properties)) != len(self.properties):
            raise ValueError(f"duplicate property names in {self.properties}")
        if thickness_um <= 0:
            raise ValueError(f"thickness_um must be positive, not {thickness_um}")
        self.digits, self.thickness_um = int(digits), float(thickness_um)
        self.region_names = np.asarray(list(region_names))
        self.path = Path(path)
        self._fh = self.path.open("w")
        self.n_frames = 0

    def __enter__(self) -> ExtXYZWriter:
        return self

    def __exit__(
        self, exc_type: type | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        self._fh.close()

    def write_frame(
        self,
        time_s: float,
        position: np.ndarray,
        props: Mapping[str, np.ndarray],
        box: tuple[float, float, float, float],
    ) -> None:
        """One frame: ``position`` (n, 2) m, ``props`` name -> (n,) or (n, c) array,
        ``box`` = (x_lo, x_hi, y_lo, y_hi) m (y_hi − y_lo is the periodic width)."""
        position = np.asarray(position, dtype=np.float64)
        if position.ndim != 2 or position.shape[1] != 2:
            raise ValueError(f"position must be (n, 2), not {position.shape}")
        n = len(position)
        missing = [p for p in self.properties if p not in props]
        extra = [p for p in props if p not in self.properties]
        if missing or extra:
            raise ValueError(f"frame properties: missing {missing}, not declared {extra}")
        x_lo, x_hi, y_lo, y_hi = (float(b) for b in box)
        if not (x_hi > x_lo and y_hi > y_lo):
            raise ValueError(f"box (x_lo, x_hi, y_lo, y_hi) = {box} is empty")

        real = f"%.{self.digits}g"
        spec: list[str] = []  # Properties entries
        fmts: list[str] = []  # per-column formats ("0" is a literal zero, no value)
        cols: list[np.ndarray] = []
        pos = position * UM
        spec.append("pos:R:3")
        fmts += [real, real, "0"]
        cols += [pos[:, 0], pos[:, 1]]
        for name in self.properties:
            a = np.asarray(props[name])
            if a.shape[:1] != (n,):
                raise ValueError(f"property {name!r} has shape {a.shape}, expected ({n}, ...)")
            if name == "region":
                r = a.astype(np.int64)
                if r.min(initial=0) < 0 or r.max(initial=0) >= len(self.region_names):
                    raise ValueError(f"region values outside 0..{len(self.region_names) - 1}")
                spec.insert(0, "species:S:1")
                fmts.insert(0, "%s")
                cols.insert(0, self.region_names[r])
                spec.append("region:I:1")
                fmts.append("%d")
                cols.append(r)
            elif name == "velocity":
                _check(name, a, 2)
                spec.append("velo:R:3")
                fmts += [real, real, "0"]
                cols += [a[:, 0], a[:, 1]]
            elif name == "stress":
                _check(name, a, 3)
                spec += ["sigma_xx:R:1", "sigma_yy:R:1", "sigma_xy:R:1"]
                fmts += [real] * 3
                cols += [a[:, 0], a[:, 1], a[:, 2]]
            else:
                integer = a.dtype.kind in "biu"
                c = 1 if a.ndim == 1 else int(np.prod(a.shape[1:]))
                spec.append(f"{name}:{'I' if integer else 'R'}:{c}")
                fmts += ["%d" if integer else real] * c
                a2 = a.reshape(n, c).astype(np.int64 if integer else np.float64)
                cols += [a2[:, k] for k in range(c)]

        t = self.thickness_um
        lattice = (x_hi - x_lo) * UM, 0, 0, 0, (y_hi - y_lo) * UM, 0, 0, 0, t
        origin = x_lo * UM, y_lo * UM, -0.5 * t
        header = (
            f'Lattice="{_join(lattice)}" Origin="{_join(origin)}" '
            f"Properties={':'.join(spec)} Time={float(time_s)!r} "
            f'pbc="F T F" units="{UNITS}"'
        )
        self._fh.write(f"{n}\n{header}\n")
        row = " ".join(fmts) + "\n"
        for a in range(0, n, CHUNK_ROWS):
            b = min(n, a + CHUNK_ROWS)
            table = np.empty((b - a, len(cols)), dtype=object)
            for j, col in enumerate(cols):
                table[:, j] = col[a:b]
            self._fh.write((row * (b - a)) % tuple(table.ravel().tolist()))
        self._fh.flush()
        self.n_frames += 1


def _check(name: str, a: np.ndarray, c: int) -> None:
    if a.ndim != 2 or a.shape[1] != c:
        raise ValueError(f"property {name!r} must be (n, {c}), not {a.shape}")


def _join(values: Sequence[float]) -> str:
    return " ".join(f"{float(v):.10g}" for v in values)


_PAIR = re.compile(r'(\w+)=(?:"([^"]*)"|(\S+))')
_TYPES = {"R": np.float64, "I": np.int64, "S": str, "L": str}


def parse_header(line: str) -> dict:
    """The comment line's key=value pairs; Lattice (3, 3) and Origin (3,) as arrays, pbc as
    a tuple of bools, Time as a float, Properties as a list of (name, type, ncols)."""
    info: dict = {}
    for key, quoted, bare in _PAIR.findall(line):
        info[key] = quoted if bare == "" else bare
    if "Lattice" in info:
        info["Lattice"] = np.array(info["Lattice"].split(), dtype=np.float64).reshape(3, 3)
    if "Origin" in info:
        info["Origin"] = np.array(info["Origin"].split(), dtype=np.float64)
    if "pbc" in info:
        info["pbc"] = tuple(v in ("T", "True", "1") for v in info["pbc"].split())
    if "Time" in info:
        info["Time"] = float(info["Time"])
    if "Properties" in info:
        f = info["Properties"].split(":")
        if len(f) % 3:
            raise ValueError(f"Properties {info['Properties']!r} is not name:type:ncols triples")
        info["Properties"] = [(f[k], f[k + 1], int(f[k + 2])) for k in range(0, len(f), 3)]
    return info


def read_extxyz(path: str | Path) -> list[dict]:
    """Frames of an extended XYZ file, each {"info": parse_header(...), "arrays": {name:
    (n,) or (n, ncols) array}}, in the file's units (a small reader, for tests)."""
    lines = Path(path).read_text().splitlines()
    frames, k = [], 0
    while k < len(lines) and lines[k].strip():
        n = int(lines[k])
        info = parse_header(lines[k + 1])
        body = [ln.split() for ln in lines[k + 2 : k + 2 + n]]
        if len(body) != n:
            raise ValueError(f"{path}: frame {len(frames)} has {len(body)} of {n} lines")
        props = info.get("Properties", [("species", "S", 1), ("pos", "R", 3)])
        width = sum(c for _, _, c in props)
        if any(len(r) != width for r in body):
            raise ValueError(f"{path}: frame {len(frames)}: a line has not {width} columns")
        table = np.array(body, dtype=str).reshape(n, width)
        arrays, col = {}, 0
        for name, typ, c in props:
            a = table[:, col : col + c].astype(_TYPES[typ])
            arrays[name] = a[:, 0] if c == 1 else a
            col += c
        frames.append({"info": info, "arrays": arrays})
        k += 2 + n
    return frames

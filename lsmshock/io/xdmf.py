"""``frames.xdmf``: an XDMF 2 index of ``frames.h5`` that ParaView opens directly.

Layout (XDMF Version 2.0; all heavy data stays in ``frames.h5``)::

    Domain / Grid "frames" (Collection, Temporal)
        Grid "frame_<k>" (Uniform), one per COMPLETE frame k
            Time Value = time_s[k]  (seconds; ParaView's time axis)
            Topology Polyvertex, NumberOfElements = n   (one vertex per particle)
            Geometry XY <- HyperSlab of /frames/position_m, start (k, 0, 0), count (1, n, 2)
            Attribute per other field (Center Node), each a HyperSlab of frame k:
                1 component   Scalar  <name>
                2 components  Vector  <name>        (x, y): ParaView's XDMF Reader adds z = 0
                3 components  Scalar  <name>_xx, <name>_yy, <name>_xy, one per component

The HDF5 file is named relative to the XDMF file, so the run directory can be moved.  Each
Attribute carries its unit as ``Information Name="unit"``.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np

from lsmshock.io.frames_h5 import GROUP, open_frames, specs_of
from lsmshock.io.outdir import write_text

POSITION = "position_m"
TENSOR_SUFFIXES = ("xx", "yy", "xy")
#: numpy kind + itemsize -> XDMF (NumberType, Precision)
NUMBER_TYPES = {"f": "Float", "i": "Int", "u": "UInt"}


def _number_type(dtype: np.dtype) -> dict[str, str]:
    kind = NUMBER_TYPES[dtype.kind]
    if dtype.itemsize == 1:
        kind = "UChar" if dtype.kind == "u" else "Char"
    return {"NumberType": kind, "Precision": str(dtype.itemsize)}


def _dims(shape: tuple[int, ...]) -> str:
    return " ".join(str(int(d)) for d in shape)


def _hyperslab(
    parent: ET.Element, source: str, ds: h5py.Dataset, k: int, component: int | None
) -> None:
    """A DataItem selecting frame ``k`` (and one component, if given) of ``ds``."""
    shape = ds.shape
    start, stride, count = [k, 0], [1, 1], [1, shape[1]]
    result = [shape[1]]
    if ds.ndim == 3:
        start.append(component or 0)
        stride.append(1)
        count.append(1 if component is not None else shape[2])
        if component is None:
            result.append(shape[2])
    slab = ET.SubElement(
        parent, "DataItem", ItemType="HyperSlab", Type="HyperSlab", Dimensions=_dims(result)
    )
    select = ET.SubElement(
        slab, "DataItem", Dimensions=f"3 {ds.ndim}", Format="XML", NumberType="Int"
    )
    select.text = " ".join(str(v) for v in (*start, *stride, *count))
    heavy = ET.SubElement(
        slab, "DataItem", Dimensions=_dims(shape), Format="HDF", **_number_type(ds.dtype)
    )
    heavy.text = f"{source}:{ds.name}"


def _attribute(grid: ET.Element, name: str, kind: str, unit: str) -> ET.Element:
    attr = ET.SubElement(grid, "Attribute", Name=name, AttributeType=kind, Center="Node")
    ET.SubElement(attr, "Information", Name="unit", Value=unit)
    return attr


def _tree(f: h5py.File, source: str) -> ET.ElementTree:
    g, specs = f[GROUP], specs_of(f)
    if POSITION not in specs or specs[POSITION].components != 2:
        raise ValueError(f"{f.filename}: needs a 2-component /{GROUP}/{POSITION}")
    n, n_frames = int(f.attrs["n_particles"]), int(f.attrs["n_frames"])
    times = g["time_s"][:n_frames]
    root = ET.Element("Xdmf", Version="2.0")
    collection = ET.SubElement(
        ET.SubElement(root, "Domain"),
        "Grid",
        Name="frames",
        GridType="Collection",
        CollectionType="Temporal",
    )
    for k in range(n_frames):
        grid = ET.SubElement(collection, "Grid", Name=f"frame_{k:06d}", GridType="Uniform")
        ET.SubElement(grid, "Time", Value=repr(float(times[k])))
        topo = {"TopologyType": "Polyvertex", "NumberOfElements": str(n), "NodesPerElement": "1"}
        ET.SubElement(grid, "Topology", topo)
        _hyperslab(ET.SubElement(grid, "Geometry", GeometryType="XY"), source, g[POSITION], k, None)
        for name, spec in specs.items():
            if name == POSITION or spec.components > 3:  # slot forces: no XDMF attribute type
                continue
            if spec.components == 3:
                for c, suffix in enumerate(TENSOR_SUFFIXES):
                    attr = _attribute(grid, f"{name}_{suffix}", "Scalar", spec.unit)
                    _hyperslab(attr, source, g[name], k, c)
            else:
                kind = "Scalar" if spec.components == 1 else "Vector"
                _hyperslab(_attribute(grid, name, kind, spec.unit), source, g[name], k, None)
    ET.indent(root, space=" ")
    return ET.ElementTree(root)


def write_xdmf(h5_path: str | Path, xdmf_path: str | Path) -> None:
    """Write (atomically replace) ``xdmf_path`` indexing the complete frames of ``h5_path``."""
    xdmf_path = Path(xdmf_path)
    source = Path(os.path.relpath(Path(h5_path).resolve(), xdmf_path.resolve().parent)).as_posix()
    with open_frames(h5_path) as f:
        tree = _tree(f, source)
    body = ET.tostring(tree.getroot(), encoding="unicode")
    write_text(xdmf_path, f'<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n{body}\n')

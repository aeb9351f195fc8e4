"""``sample.h5``: a Sample on disk, with units, the resolved config and provenance.

Layout (format ``lsmshock.sample`` version 1; every dataset has a ``unit`` attribute)::

    /particles/position_m (n, 2) f8   region (n,) u1   lattice_row, lattice_col (n,) i4
              /grain_id (n,) i4                       [only with grains]
    /bonds/pairs (m, 2) i4 (i < j)   class (m,) u1   threshold_j (m,) f8
    /voids/center_m (k, 2) f8   diameter_m (k,) f8   removed_sites (k,) i8
    /grains/seed_m (g, 2) f8   orientation_deg (g,) f8  [only with grains]
    attrs: format, format_version, config_toml, versions_json, seed, content_sha256,
           region_names_json, bond_class_names_json, and the geometry scalars.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from lsmshock.sample import BOND_CLASS_NAMES, REGION_NAMES, Sample

FORMAT, FORMAT_VERSION = "lsmshock.sample", 1

#: Sample attribute -> (HDF5 path, unit)
LAYOUT = {
    "position_m": ("particles/position_m", "m"),
    "region": ("particles/region", "1"),
    "lattice_row": ("particles/lattice_row", "1"),
    "lattice_col": ("particles/lattice_col", "1"),
    "grain_id": ("particles/grain_id", "1"),
    "bonds": ("bonds/pairs", "1"),
    "bond_class": ("bonds/class", "1"),
    "bond_threshold_j": ("bonds/threshold_j", "J"),
    "void_center_m": ("voids/center_m", "m"),
    "void_diameter_m": ("voids/diameter_m", "m"),
    "void_sites": ("voids/removed_sites", "1"),
    "grain_seed_m": ("grains/seed_m", "m"),
    "grain_orientation_deg": ("grains/orientation_deg", "deg"),
}
SCALARS = {
    "spacing_m": float,
    "thickness_m": float,
    "length_m": float,
    "width_m": float,
    "n_rows": int,
    "n_cols": int,
    "sample_col0": int,
    "porosity": float,
}


def write_sample(
    path: str | Path, sample: Sample, config_toml: str, seed: int, versions: dict
) -> None:
    """Write ``sample`` to ``path`` (overwritten)."""
    with h5py.File(path, "w", track_order=True) as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["config_toml"] = config_toml
        f.attrs["versions_json"] = json.dumps(versions, sort_keys=True)
        f.attrs["seed"] = seed
        f.attrs["content_sha256"] = sample.content_sha256()
        f.attrs["region_names_json"] = json.dumps(REGION_NAMES)
        f.attrs["bond_class_names_json"] = json.dumps(BOND_CLASS_NAMES)
        for name in SCALARS:
            f.attrs[name] = getattr(sample, name)
        for name, (where, unit) in LAYOUT.items():
            a = getattr(sample, name)
            if a is None:
                continue
            big = a.size > 4096
            ds = f.create_dataset(
                where,
                data=a,
                compression="gzip" if big else None,
                compression_opts=1 if big else None,
                shuffle=big,
            )
            ds.attrs["unit"] = unit


def read_sample(path: str | Path) -> Sample:
    """Read a ``sample.h5``; checks the format and the content hash."""
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{path}: not an lsmshock sample file")
        if int(f.attrs["format_version"]) > FORMAT_VERSION:
            raise ValueError(
                f"{path}: sample format {f.attrs['format_version']} is newer "
                f"than this lsmshock reads ({FORMAT_VERSION})"
            )
        arrays = {
            name: (np.asarray(f[where]) if where in f else None)
            for name, (where, _) in LAYOUT.items()
        }
        scalars = {name: tp(f.attrs[name]) for name, tp in SCALARS.items()}
        stored = str(f.attrs["content_sha256"])
    sample = Sample(**arrays, **scalars)
    if sample.content_sha256() != stored:
        raise ValueError(f"{path}: content hash mismatch (file damaged or edited)")
    return sample


def read_sample_config(path: str | Path) -> str:
    """The resolved config TOML stored inside a sample file."""
    with h5py.File(path, "r") as f:
        return str(f.attrs["config_toml"])

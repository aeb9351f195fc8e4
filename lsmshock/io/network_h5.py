"""``network.h5``: the bond network a run stepped (network.Network), so that analysis
reads what the run used instead of rebuilding it from sample.h5 and the config.

Layout (format ``lsmshock.network`` version 1): one dataset per array field of Network
(``/neighbour`` (n, 6) i4, ``/tri_mask`` (n, 6) u1, ``/bond_id``, ``/intact0``,
``/threshold_j`` (n, 6) f4 or (1, 1) f8, ``/blocks`` (6, 4, 2, 2) N/m,
``/knks`` (6, 4, 2) N/m, ``/directions``, ``/reference_m`` (n, 2) m), each with a
``unit`` attribute; the scalars (mass_kg, width_m, spacing_m, area_m2, thickness_m,
contact_kn, n_dropped_bonds, law, rot_kn, rot_ks, rot_kb, rot_ks_break, inertia_kg_m2) as root
attributes.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import h5py
import numpy as np

from lsmshock.io.outdir import atomic_path
from lsmshock.network import Network

FORMAT, FORMAT_VERSION = "lsmshock.network", 1
UNITS = {
    "reference_m": "m",
    "threshold_j": "J",
    "blocks": "N/m",
    "knks": "N/m",
    "directions": "1",
}


def write_network(path: str | Path, net: Network) -> None:
    """Write ``net`` to ``path`` atomically (big arrays gzip-compressed)."""
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", track_order=True) as f:
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = FORMAT_VERSION
            for field in dataclasses.fields(net):
                value = getattr(net, field.name)
                if isinstance(value, np.ndarray):
                    big = value.size > 4096
                    ds = f.create_dataset(
                        field.name,
                        data=value,
                        compression="gzip" if big else None,
                        compression_opts=1 if big else None,
                        shuffle=big,
                    )
                    ds.attrs["unit"] = UNITS.get(field.name, "1")
                else:
                    f.attrs[field.name] = value


def read_network(path: str | Path) -> Network:
    """The Network stored at ``path``; ValueError if it is not a network file this
    lsmshock reads."""
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{path}: not an lsmshock network file")
        if int(f.attrs["format_version"]) > FORMAT_VERSION:
            raise ValueError(
                f"{path}: network format {f.attrs['format_version']} is newer than this "
                f"lsmshock reads ({FORMAT_VERSION})"
            )
        values = {}
        for field in dataclasses.fields(Network):
            if field.name in f:
                values[field.name] = np.asarray(f[field.name])
            elif field.name in f.attrs:
                value = f.attrs[field.name]
                values[field.name] = value if isinstance(value, str) else value.item()
            # else: a field added since (the spring law's), left at its default
    return Network(**values)

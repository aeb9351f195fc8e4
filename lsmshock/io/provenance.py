"""What produced an output: package versions and the platform."""

from __future__ import annotations

import platform
import sys
from importlib import metadata


def versions() -> dict[str, str]:
    """Versions of lsmshock, Python and the numerical stack (absent ones as "missing")."""
    out = {
        "lsmshock": _version("lsmshock"),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
    }
    for pkg in ("numpy", "scipy", "numba", "h5py", "tomli-w"):
        out[pkg] = _version(pkg)
    return out


def _version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "missing"

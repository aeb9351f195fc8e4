"""What produced an output: package versions, the code and the platform."""

from __future__ import annotations

import platform
import subprocess
import sys
from functools import cache
from importlib import metadata
from pathlib import Path

from lsmshock.kernels import kernel_digest

PACKAGE_DIR = Path(__file__).resolve().parents[1]


def versions() -> dict[str, str]:
    """Versions of lsmshock, Python and the numerical stack (absent ones as "missing"),
    the digest of the kernels' sources (``kernels``: the Numba cache's key, so two runs
    with the same digest stepped the same machine code's source) and the git commit the
    package was imported from (``source``: ``<sha>``, ``<sha>-dirty`` with uncommitted
    changes to tracked files, or "not a git checkout" for an installed wheel)."""
    out = {
        "lsmshock": _version("lsmshock"),
        "source": source_commit(),
        "kernels": kernel_digest(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
    }
    for pkg in ("numpy", "scipy", "numba", "h5py", "tomli-w"):
        out[pkg] = _version(pkg)
    return out


@cache
def source_commit() -> str:
    """The git commit of the lsmshock checkout holding this package (its top level is
    the package's parent), "-dirty" appended when a tracked file differs from it; "not a
    git checkout" where git or such a checkout is missing."""

    def git(*args: str) -> str:
        done = subprocess.run(
            ["git", "-C", str(PACKAGE_DIR), *args],
            capture_output=True, text=True, timeout=10, check=True,
        )  # fmt: skip
        return done.stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != PACKAGE_DIR.parent:
            return "not a git checkout"  # installed inside some other repository
        sha = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.SubprocessError):
        return "not a git checkout"
    return f"{sha}-dirty" if dirty else sha


def _version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "missing"

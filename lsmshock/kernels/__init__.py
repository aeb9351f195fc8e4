"""Numba kernels: arrays and plain numbers in, preallocated arrays out, no config objects.

Compile flags live here, in one place. Every kernel has a slow NumPy twin in the tests.

The cache. Numba keys a cached function on its own source file only: ``run_steps``
(integrate.py) compiles the kernels of bonds.py, contact.py and rotational.py into
itself, and after an edit of one of those its cached machine code would still be loaded,
silently running the old physics (this happened twice while the rotational law was
written). So the cache lives in a directory named by a digest of every kernel source:
``$NUMBA_CACHE_DIR/lsmshock-kernels-<digest>``, or ``~/.cache/lsmshock/kernels-<digest>``
when NUMBA_CACHE_DIR is unset (XDG_CACHE_HOME is honoured). Changed kernels compile
afresh; old directories can be deleted at will.
"""

import hashlib
import os
from pathlib import Path

import numba

JIT = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}


def kernel_digest() -> str:
    """First 12 hex digits of the SHA-256 of the kernels' sources (this package)."""
    h = hashlib.sha256()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def _cache_dir() -> str:
    if numba.config.CACHE_DIR:
        return os.path.join(numba.config.CACHE_DIR, f"lsmshock-kernels-{kernel_digest()}")
    home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(home, "lsmshock", f"kernels-{kernel_digest()}")


numba.config.CACHE_DIR = _cache_dir()


def cache_is_warm() -> bool:
    """Whether this version's kernels were compiled and cached before (an index file
    in the cache directory): if not, the first run spends about a minute compiling."""
    path = Path(numba.config.CACHE_DIR)
    return path.is_dir() and any(path.rglob("*.nbi"))


def njit(parallel: bool = False, contract: bool = False, inline: bool = False):
    """The project's jit decorator: cached, NumPy error model, optionally parallel.

    ``contract``: let LLVM fuse a * b + c into one FMA (``fastmath={"contract"}``, no
    other fast-math licence). Still deterministic and the same for any thread count; the
    results move in the last bit. Used by the bond kernel (6 % faster there).

    ``inline``: Numba inlines the function's IR into every kernel that calls it
    (``inline="always"``), for helpers called per bond, pair or particle inside a
    parallel loop. A helper compiled as a separate function and handed arrays costs
    a call and the arrays' reference counting each time: the contacts of broken bonds
    ran 1.9x slower through one such helper (docs/performance.md "Helpers inlined").
    The arithmetic is the same, so are the results, bit for bit.
    """
    extra = {"fastmath": {"contract"}} if contract else {}
    if inline:
        extra["inline"] = "always"
    return numba.njit(parallel=parallel, **JIT, **extra)

"""Numba kernels: arrays and plain numbers in, preallocated arrays out, no config objects.

Compile flags live here, in one place. Every kernel has a slow NumPy twin in the tests.
"""

import numba

JIT = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}


def njit(parallel: bool = False, contract: bool = False):
    """The project's jit decorator: cached, NumPy error model, optionally parallel.

    ``contract``: let LLVM fuse a * b + c into one FMA (``fastmath={"contract"}``, no
    other fast-math licence). Still deterministic and the same for any thread count; the
    results move in the last bit. Used by the bond kernel (6 % faster there).
    """
    extra = {"fastmath": {"contract"}} if contract else {}
    return numba.njit(parallel=parallel, **JIT, **extra)

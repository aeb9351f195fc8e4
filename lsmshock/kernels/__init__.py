"""Numba kernels: arrays and plain numbers in, preallocated arrays out, no config objects.

Compile flags live here, in one place. Every kernel has a slow NumPy twin in the tests.
"""

import numba

JIT = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}


def njit(parallel: bool = False):
    """The project's jit decorator: cached, NumPy error model, optionally parallel."""
    return numba.njit(parallel=parallel, **JIT)

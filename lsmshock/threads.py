"""How many threads a run uses, and how they wait: the two settings that decide whether
a run shares a machine well.

Waiting. Numba's parallel loops run on its threading layer, here GNU OpenMP. By default
libgomp's threads spin at every barrier; a step has two to five parallel regions, so a
run that loses a core to another job for one time slice stalls every region of the
step. Measured on configs/small.toml, 2 threads each (scripts/bench_contention.py,
docs/results/contention.jsonl): two runs side by side kept 0.02-0.22 of the quiet rate
each (median 0.04) with spinning barriers and 0.49-0.60 (median 0.54, a fair share) with
``OMP_WAIT_POLICY=PASSIVE``, whose cost alone is within the noise (4.0-4.8 s against
4.0-4.5 s). libgomp reads the variable once, when it is loaded (at the first parallel kernel
of the process), so it is set here, on import of the package, unless the user's
environment already says otherwise.

Count. The default is the CPUs this process may run on (``os.sched_getaffinity``, which
Numba's pool size already follows), capped by Slurm's ``SLURM_CPUS_PER_TASK`` where a
job step's affinity is wider than its allocation.
"""

from __future__ import annotations

import os

WAIT_POLICY = "PASSIVE"


def quiet_barriers() -> str:
    """Set ``OMP_WAIT_POLICY`` to PASSIVE unless it is set; returns the policy in effect.
    Without effect once the OpenMP runtime is loaded (call before the first parallel
    kernel; the package does on import)."""
    return os.environ.setdefault("OMP_WAIT_POLICY", WAIT_POLICY)


def available_cpus() -> int:
    """CPUs this process may use: its affinity mask, capped by SLURM_CPUS_PER_TASK."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        n = os.cpu_count() or 1
    slurm = os.environ.get("SLURM_CPUS_PER_TASK", "")
    if slurm.isdigit() and int(slurm) > 0:
        n = min(n, int(slurm))
    return max(1, n)


def max_threads() -> int:
    """The size of Numba's thread pool (``NUMBA_NUM_THREADS``; by default the CPUs of
    this process's affinity mask)."""
    import numba

    return int(numba.config.NUMBA_NUM_THREADS)


def default_threads() -> int:
    """The thread count of a run that does not say: the available CPUs, within Numba's
    pool."""
    return max(1, min(available_cpus(), max_threads()))


def threads_error(threads: int | None) -> str | None:
    """Why ``--threads`` cannot be used here (naming the option and the range), or None."""
    if threads is None or 1 <= threads <= max_threads():
        return None
    return (
        f"--threads {threads}: between 1 and {max_threads()} here (the CPUs this process "
        "may use, or NUMBA_NUM_THREADS)"
    )


def use_threads(threads: int | None) -> int:
    """Set Numba's thread count (``None``: the default) and return it; ValueError when
    ``threads`` is outside 1..max_threads()."""
    import numba

    msg = threads_error(threads)
    if msg is not None:
        raise ValueError(msg)
    numba.set_num_threads(default_threads() if threads is None else int(threads))
    return numba.get_num_threads()

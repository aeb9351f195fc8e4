"""``lsmshock sweep``: parameter studies as many run directories, on one machine or beyond.

- ``spec``: what a sweep is (base config, ``--grid`` / ``--zip`` axes, fixed ``--set``
  overrides) and its points, stored in DIR/sweep.json + DIR/base.toml; ``parse``: the
  axes from the command line and the sweep file form;
- ``manifest``: DIR/manifest.csv (a row per point: status, wall time, exit code), written
  atomically under a lock, and the locks that keep two processes out of one directory;
- ``point``: one point run in this process (``lsmshock sweep-point DIR --index I``): the
  body every executor runs in a subprocess (a Slurm array task runs it directly);
- ``drive``: ``lsmshock sweep`` itself: refuse another sweep's DIR, lock it, run what
  is left, compare;
- ``executors``: the local pool (``--jobs J --threads T``) and dask.distributed;
  ``slurm``: the job-array script;
- ``progress``: a line per point as it starts and ends, with an ETA;
- ``aggregate``: DIR/comparison/ (the comparison table, the aggregate over the seed axis,
  the figures).

docs/sweeps.md describes the commands and files.
"""

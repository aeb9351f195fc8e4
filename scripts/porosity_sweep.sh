#!/usr/bin/env bash
# The source's porosity series (Yu & He 2017, Fig. 12; docs/model.md §9) through `lsmshock
# sweep` (docs/sweeps.md): one run per porosity (x seed) of configs/pzt_9p3.toml, in
# parallel within the CPUs, then the comparison in $OUT/comparison ($OUT: runs/porosity-sweep;
# configs/sweeps/porosity.toml writes runs/sweep, another sweep). Running it again
# skips completed runs and resumes interrupted ones; a failed run does not stop the others.
#
#   scripts/porosity_sweep.sh                                  # full width, 4 runs
#   SEEDS="93 1 2" scripts/porosity_sweep.sh --jobs 1 --threads 2
#   POROSITIES="0.093 0.12" EXTRA="--set lattice.width_m=2e-4" scripts/porosity_sweep.sh
#
# Further arguments go to `lsmshock sweep` (the study with seeds is also a sweep file:
# lsmshock sweep configs/sweeps/porosity.toml --analyze).
set -euo pipefail
cd "$(dirname "$0")/.."
POROSITIES=${POROSITIES:-"0.005 0.05 0.093 0.12"}
args=(--grid "voids.porosity=${POROSITIES// /,}" --set "voids.tolerance=${TOLERANCE:-0.004}")
if [ -n "${SEEDS:-}" ]; then args+=(--grid "seed=${SEEDS// /,}"); fi
# shellcheck disable=SC2086
exec lsmshock sweep "${CONFIG:-configs/pzt_9p3.toml}" "${args[@]}" --out "${OUT:-runs/porosity-sweep}" \
  --analyze ${EXTRA:-} "$@"

#!/usr/bin/env bash
# The source's porosity series (Yu & He 2017, Fig. 12; MODEL.md §9): one run per
# porosity of configs/pzt_9p3.toml with --set, then one `lsmshock analyze` over all runs
# (shielded length, shield ratio and mean damage against porosity in runs/sweep/comparison).
#
#   scripts/porosity_sweep.sh                         # full width (0.4 mm), ~4 x 30 min here
#   POROSITIES="0.093 0.12" EXTRA="--set lattice.width_m=2e-4" scripts/porosity_sweep.sh
#
# A run that is already complete is skipped; an interrupted one is resumed; a failed run
# does not stop the others (the comparison covers the runs that completed).
set -uo pipefail
cd "$(dirname "$0")/.."
CONFIG=${CONFIG:-configs/pzt_9p3.toml}
OUT=${OUT:-runs/sweep}
POROSITIES=${POROSITIES:-"0.005 0.05 0.093 0.12"}
EXTRA=${EXTRA:-}
# one 50 um void is 0.3 % of a 1.6 x 0.4 mm sample: the 0.5 % case needs a wider tolerance
TOLERANCE=${TOLERANCE:-0.004}

done_runs=()
for p in $POROSITIES; do
  dir="$OUT/p$p"
  if [ -f "$dir/run.json" ] && grep -q '"status": "completed"' "$dir/run.json"; then
    echo "== $dir: already completed"
  elif [ -f "$dir/checkpoint.npz" ]; then
    echo "== $dir: resuming"
    # shellcheck disable=SC2086
    lsmshock run "$CONFIG" --set voids.porosity="$p" --set voids.tolerance="$TOLERANCE" \
      $EXTRA --out "$dir" --resume || { echo "== $dir: failed ($?)"; continue; }
  else
    echo "== $dir: porosity $p"
    # shellcheck disable=SC2086
    lsmshock run "$CONFIG" --set voids.porosity="$p" --set voids.tolerance="$TOLERANCE" \
      $EXTRA --out "$dir" --overwrite || { echo "== $dir: failed ($?)"; continue; }
  fi
  done_runs+=("$dir")
done
if [ ${#done_runs[@]} -gt 0 ]; then
  lsmshock analyze "${done_runs[@]}" --reuse --out "$OUT/comparison"
fi

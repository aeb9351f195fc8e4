#!/usr/bin/env bash
# Is a local sweep of J = 2 points at 1 thread faster than the same points one after
# another at 2 threads? Four points of the porosity series (9.3 and 12 %, seeds 93 and 1)
# cut to 100 ns, both ways, alternating (J2 J1 J1 J2), in one sitting; appends one JSON
# line per sweep (wall time) to $OUT/ratio.jsonl (docs/sweeps.md, "Measured";
# docs/results/sweep_ratio_pzt_100ns.jsonl).
#
#   OUT=runs/sweep-ratio scripts/studies/sweep_ratio.sh
set -u
cd "$(dirname "$0")/../.."
OUT=${OUT:-runs/sweep-ratio}
mkdir -p "$OUT"
ARGS=(sweep configs/pzt_9p3.toml --grid voids.porosity=0.093,0.12 --grid seed=93,1
      --set voids.tolerance=0.004 --set run.duration_s=1e-7)
one() {  # name jobs threads
  local t0 t1 rc
  t0=$(date +%s.%N)
  lsmshock "${ARGS[@]}" --out "$OUT/$1" --jobs "$2" --threads "$3" > "$OUT/$1.log" 2>&1
  rc=$?
  t1=$(date +%s.%N)
  printf '{"sweep": "%s", "jobs": %s, "threads": %s, "rc": %s, "wall_s": %s}\n' \
    "$1" "$2" "$3" "$rc" "$(echo "$t1 - $t0" | bc)" >> "$OUT/ratio.jsonl"
}
for round in 1 2; do
  if [ "$round" -eq 1 ]; then one "j2t1_r$round" 2 1; one "j1t2_r$round" 1 2
  else one "j1t2_r$round" 1 2; one "j2t1_r$round" 2 1; fi
done
cat "$OUT/ratio.jsonl"

#!/usr/bin/env bash
# Damage of one shattering void against the time step and the friction cap's time T
# (README "Speed against accuracy": "The friction cap and the step").
#
# The scene: configs/pzt_0p5.toml cut to a 0.4 x 0.2 mm dense polycrystal holding one
# 50 um void (porosity 2.45 %), under the same 0.5 mm flyer at 300 m/s, 200 ns.
# Each run is "NAME DT_SAFETY CAP_TIME FRICTION [LAW]" (LAW: contact.friction_law,
# capped unless given); broken bonds at 100 and 200 ns are read from each run's
# series.csv and printed as a table.
#
#   scripts/studies/friction_cap_series.sh                       # every row, into runs/cap_series
#   OUT=runs/x ROWS="dt09_T09 dt01_T09" scripts/studies/friction_cap_series.sh
#   THREADS=1 JOBS=2 scripts/studies/friction_cap_series.sh      # two runs at a time, 1 thread each
set -euo pipefail

OUT=${OUT:-runs/cap_series}
THREADS=${THREADS:-1}
JOBS=${JOBS:-2}
declare -A SPEC=(
    [dt09_T09]="0.9 0.9 0.3"   # the shipped law and step
    [dt01_T09]="0.1 0.9 0.3"   # the same law, a 9x finer step
    [dt05_T05]="0.5 0.5 0.3"   # T = dt: the law as it was when the cap followed the step
    [dt035_T035]="0.35 0.35 0.3"
    [dt02_T02]="0.2 0.2 0.3"
    [dt01_T01]="0.1 0.1 0.3"
    [dt09_mu0]="0.9 0.9 0.0"   # no friction: the cap plays no part
    [dt02_mu0]="0.2 0.9 0.0"
    [dt09_spring]="0.9 0.9 0.3 spring"   # the spring-slider: sticks up to mu f_n
    [dt02_spring]="0.2 0.9 0.3 spring"
)
ROWS=${ROWS:-"dt09_T09 dt01_T09 dt05_T05 dt035_T035 dt02_T02 dt01_T01 dt09_mu0 dt02_mu0
    dt09_spring dt02_spring"}

run_one() {
    local name=$1 dt cap mu law
    read -r dt cap mu law <<<"${SPEC[$name]}"
    lsmshock run configs/pzt_0p5.toml --out "$OUT/$name" --overwrite --threads "$THREADS" \
        --set lattice.length_m=4e-4 --set lattice.width_m=2e-4 \
        --set voids.porosity=0.0245 --set voids.tolerance=0.02 \
        --set run.duration_s=2e-7 --set output.frame_interval_s=5e-8 \
        --set run.dt_safety="$dt" --set contact.friction_cap_time="$cap" \
        --set contact.friction="$mu" --set contact.friction_law="${law:-capped}" \
        --set loading.kind=flyer --set loading.pulse_duration_s=0 \
        --set loading.velocity_m_s=300 >"$OUT/$name.log" 2>&1
}

mkdir -p "$OUT"
running=0
for name in $ROWS; do
    [[ -n ${SPEC[$name]:-} ]] || { echo "unknown row $name (rows: ${!SPEC[*]})" >&2; exit 2; }
    run_one "$name" &
    running=$((running + 1))
    if ((running >= JOBS)); then wait -n; running=$((running - 1)); fi
done
wait

python - "$OUT" $ROWS <<'EOF'
import json, sys
from pathlib import Path
import pandas as pd
out, rows = Path(sys.argv[1]), sys.argv[2:]
print("| run | dt (x bound) | T (x bound) | friction | law | steps | wall s | broken at 100 ns (transgranular) | at 200 ns |")
print("|---|---|---|---|---|---|---|---|---|")
for name in rows:
    d = out / name
    s, r = pd.read_csv(d / "series.csv"), json.loads((d / "run.json").read_text())
    cfg = (d / "config.toml").read_text()
    def at(t):
        row = s.iloc[(s.time_s - t).abs().idxmin()]
        b, g = int(row.broken_bonds), int(row.broken_gb_bonds)
        return f"{b:,} ({b - g:,})".replace(",", " ")
    get = lambda key: next(l.split("=")[1].strip() for l in cfg.splitlines() if l.startswith(key + " "))
    law = get("friction_law").strip('"')
    print(f"| {name} | {get('dt_safety')} | {get('friction_cap_time')} | {get('friction')} | {law} | "
          f"{r['step']} | {r['wall_s_total']:.0f} | {at(1e-7)} | {at(2e-7)} |")
EOF

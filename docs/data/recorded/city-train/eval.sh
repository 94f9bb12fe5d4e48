#!/bin/bash
# Held-out city evaluation of policies against no intervention and the rule on the same days:
# dfw-city-v1, each run a day of its OD model, root seed 31337 (not the training pool's root 0,
# the selection root 10000 or the held-out root 20000 of the training run), without DCB and
# with the DCB heuristic at C = 7.
#   eval.sh OUTDIR RUNS MODEL...      (MODEL: a shipped name or a model file)
#   e.g. eval.sh /tmp/city-eval 10 marl-c7 marl-city > city-eval.csv
set -euo pipefail
DC="${DC:-deconflict}"
OUT="$1"; RUNS="$2"; shift 2
SEED=31337
mkdir -p "$OUT"
row() {  # dcb-label method [simulate options]
  local d=$1 m=$2; shift 2
  $DC simulate --scenario dfw-city-v1 --generator od "$@" --runs "$RUNS" --seed $SEED --json \
    --out "$OUT/sim-$d-$m" --overwrite | python3 -c "
import json,sys; d=json.loads(sys.stdin.read())
print(','.join(str(x) for x in ['$d','$m',d['runs'],d['mac_est_per_100k_fh'],d['mac_est_upper95_per_100k_fh'],d['nmac_per_fh'],d['lowc_per_fh'],d['airborne_delay_s'],d['wall_time_s']]))"
}
echo "dcb,method,runs,mac_est_per_100k_fh,mac_est_upper95_per_100k_fh,nmac_per_fh,lowc_per_fh,airborne_delay_s,wall_time_s"
for dcb in none heuristic-c7; do
  if [ $dcb = none ]; then plan=(--strategic separation); else plan=(--strategic heuristic --capacity 7); fi
  row $dcb none "${plan[@]}" --tactical none
  row $dcb rule "${plan[@]}" --tactical rule
  for model in "$@"; do
    row $dcb "$(basename "$model" .pt)" "${plan[@]}" --tactical marl --model "$model"
  done
done

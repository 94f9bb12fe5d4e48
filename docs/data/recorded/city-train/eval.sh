#!/bin/bash
# Held-out city evaluation of a policy against no intervention on the same days:
# dfw-city-v1, each run a day of its OD model, root seed 31337 (not the training pool's root 0,
# the selection root 10000 or the held-out root 20000 of the training run), without DCB and
# with the DCB heuristic at C = 7.
#   eval.sh MODEL NAME OUTDIR [RUNS]      (MODEL: a shipped name or a model file; RUNS default 10)
set -euo pipefail
DC="${DC:-deconflict}"
MODEL="$1"; NAME="$2"; OUT="$3"; RUNS="${4:-10}"
SEED=31337
mkdir -p "$OUT"
row() {  # dcb-label method [simulate options]
  local d=$1 m=$2; shift 2
  $DC simulate --scenario dfw-city-v1 --generator od "$@" --runs "$RUNS" --seed $SEED --json \
    --out "$OUT/sim-$d-$m" --overwrite | python3 -c "
import json,sys; d=json.loads(sys.stdin.read())
print(','.join(str(x) for x in ['$d','$m',d['runs'],d['mac_est_per_100k_fh'],d['mac_est_upper95_per_100k_fh'],d['nmac_per_fh'],d['lowc_per_fh'],d['airborne_delay_s'],d['wall_time_s']]))"
}
{
  echo "dcb,method,runs,mac_est_per_100k_fh,mac_est_upper95_per_100k_fh,nmac_per_fh,lowc_per_fh,airborne_delay_s,wall_time_s"
  row none none --strategic separation --tactical none
  row none "$NAME" --strategic separation --tactical marl --model "$MODEL"
  row heuristic-c7 none --strategic heuristic --capacity 7 --tactical none
  row heuristic-c7 "$NAME" --strategic heuristic --capacity 7 --tactical marl --model "$MODEL"
} > "$OUT/city-$NAME.csv"
cat "$OUT/city-$NAME.csv"

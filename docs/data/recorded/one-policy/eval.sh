#!/bin/bash
# Held-out evaluation of a policy against the goals of "one policy for every condition":
#  1. icm-paper-v1, MILP DCB at C = 1..11, low / medium / high demand (capacity sweeps);
#  2. no DCB on each network: icm-paper-v1 at every level, merges-v1 and crossings-v1 at high,
#     the policy against no intervention on the same tables;
#  3. the city (dfw-city-v1, OD demand), a network no shipped policy was trained on.
# Every point flies the tables of root seed 31337: not the training pool's root (0), the selection
# root (10000) or the held-out root (20000) of any training run.
#   eval.sh MODEL NAME OUTDIR      (MODEL: a shipped name or a model file)
set -euo pipefail
DC="${DC:-deconflict}"
MODEL="$1"; NAME="$2"; OUT="$3"
SEED=31337
mkdir -p "$OUT"
for level in low medium high; do
  $DC experiment capacity-sweep --capacities 1-11 --tactical marl --model "$MODEL" --level $level \
    --runs 30 --seed $SEED --workers 1 --out "$OUT/sweep-$NAME-$level" > /dev/null
done
row() {  # scenario level method [extra simulate options]
  local s=$1 l=$2 m=$3; shift 3
  $DC simulate --scenario "$s" --level "$l" --strategic separation "$@" --seed $SEED --json \
    --out "$OUT/sim-$s-$l-$m" --overwrite | python3 -c "
import json,sys; d=json.loads(sys.stdin.read())
print(','.join(str(x) for x in ['$s','$l','$m',d['runs'],d['mac_est_per_100k_fh'],d['mac_est_upper95_per_100k_fh'],d['tls_verdict'],d['nmac_per_fh'],d['airborne_delay_s']]))"
}
{
  echo "scenario,level,method,runs,mac_est_per_100k_fh,mac_est_upper95_per_100k_fh,tls_verdict,nmac_per_fh,airborne_delay_s"
  for spot in icm-paper-v1:low icm-paper-v1:medium icm-paper-v1:high merges-v1:high crossings-v1:high; do
    s=${spot%%:*}; l=${spot##*:}
    row "$s" "$l" none --tactical none --runs 30
    row "$s" "$l" "$NAME" --tactical marl --model "$MODEL" --runs 30
  done
  row dfw-city-v1 high none --generator od --tactical none --runs 3
  row dfw-city-v1 high "$NAME" --generator od --tactical marl --model "$MODEL" --runs 3
} > "$OUT/no-dcb-$NAME.csv"

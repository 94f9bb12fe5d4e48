#!/bin/bash
# Held-out comparison of the mixture policy with the shipped default (marl-c7), rule and none:
# 30 runs per point, simulate's tables of seed 31337 (not the training pool's root 0, the selection
# root 10000 or the held-out root 20000), the same tables for every method of a point.
set -e
DC="${DC:-deconflict}"
MODEL="$1"
for s in icm-paper-v1 merges-v1 crossings-v1; do
  for c in 7 none; do
    if [ "$c" = none ]; then strat=(--strategic separation); else strat=(--strategic heuristic --capacity $c); fi
    for m in none rule marl-c7 mix; do
      case $m in
        none|rule) tac=(--tactical $m);;
        marl-c7) tac=(--tactical marl --model marl-c7);;
        mix) tac=(--tactical marl --model "$MODEL");;
      esac
      out=$($DC simulate --scenario $s --level high "${strat[@]}" "${tac[@]}" --runs 30 --seed 31337 --json --out runs/eval-$s-$c-$m --overwrite)
      echo "$out" | python3 -c "
import json,sys; d=json.loads(sys.stdin.read())
print(','.join(str(x) for x in ['$s','$c','$m',d['mac_est_per_100k_fh'],d['mac_est_upper95_per_100k_fh'],d['tls_verdict'],d['nmac_per_fh'],d['airborne_delay_s'],d['ground_delay_s']]))"
    done
  done
done

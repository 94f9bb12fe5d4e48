#!/usr/bin/env bash
# Seeds 0, 1, 3 of ../../PREREGISTERED-ema30k.md (its addendum); run from the repository root,
# writes chain-rest.log beside this file. Every seed runs whatever the one before gave.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/ema30k
LOG=$HERE/chain-rest.log
export OMP_NUM_THREADS=1
for N in 0 1 3; do
  if [ "$(date -u +%H%M)" \> "1819" ]; then echo "seed $N not run (after 18:20) $(date -u +%T)" >> "$LOG"; continue; fi
  echo "seed $N start $(date -u +%T)" >> "$LOG"
  s=$(date +%s)
  .venv/bin/deconflict train --mixture docs/data/recorded/wide-mixture/wide.toml --dcb-method milp \
    --detection forward --episodes 30000 --pool-size 540 --eval-episodes 270 --heldout-episodes 10 \
    --anneal-lr --ppo vf_coef=0.1 --ppo ema_decay=0.98 --keep-evaluated --seed "$N" \
    --out /tmp/runs/ema30k-s"$N" > /tmp/ema30k-s"$N".out 2>&1
  echo "seed $N rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
  s=$(date +%s)
  .venv/bin/python $HERE/../noise/fly.py /tmp/runs/ema30k-s"$N"/config.json 10 80000 \
    $HERE/curve-s"$N".csv /tmp/runs/ema30k-s"$N"/evaluated/*.pt > /tmp/ema30k-fly-s"$N".out 2>&1
  echo "seed $N fly rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
  .venv/bin/python $HERE/../ema95/passes.py "$N" $HERE >> "$LOG" 2>&1
done
echo "done $(date -u +%T)" >> "$LOG"

#!/usr/bin/env bash
# The runs of ../../PREREGISTERED-ema30k.md (run from the repository root; writes chain.log beside
# this file), after ../ema95/chain.sh is done. Seed 2 decides whether seed 4 runs.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/ema30k
LOG=$HERE/chain.log
export OMP_NUM_THREADS=1
while ! grep -q "^done" $HERE/../ema95/chain.log; do sleep 10; done
for N in 2 4; do
  if [ "$(date -u +%H%M)" \> "1549" ]; then echo "seed $N not run (after 15:50) $(date -u +%T)" >> "$LOG"; continue; fi
  if [ "$N" != 2 ] && ! .venv/bin/python $HERE/../ema95/passes.py 2 $HERE >> "$LOG" 2>&1; then
    echo "seed $N not run (seed 2 did not pass) $(date -u +%T)" >> "$LOG"; continue
  fi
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
done
echo "done $(date -u +%T)" >> "$LOG"

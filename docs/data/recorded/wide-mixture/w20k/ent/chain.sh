#!/usr/bin/env bash
# The runs of ../../PREREGISTERED-entropy.md, one after the other (run from the repository root;
# writes chain.log beside this file). A seed is not started after 11:35 UTC.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/ent
LOG=$HERE/chain.log
export OMP_NUM_THREADS=1
for N in 0 2 3 1 4; do
  if [ "$(date -u +%H%M)" \> "1135" ]; then echo "seed $N not run (after 11:35) $(date -u +%T)" >> "$LOG"; continue; fi
  echo "seed $N start $(date -u +%T)" >> "$LOG"
  s=$(date +%s)
  .venv/bin/deconflict train --mixture docs/data/recorded/wide-mixture/wide.toml --dcb-method milp \
    --detection forward --episodes 20000 --pool-size 540 --eval-episodes 54 --heldout-episodes 10 \
    --anneal-lr --ppo vf_coef=0.1 --ppo ent_coef_final=0.0003 --keep-evaluated --seed "$N" \
    --out /tmp/runs/ent-s"$N" > /tmp/ent-s"$N".out 2>&1
  echo "seed $N rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
  s=$(date +%s)
  .venv/bin/python $HERE/../noise/fly.py /tmp/runs/ent-s"$N"/config.json 10 80000 \
    $HERE/curve-s"$N".csv /tmp/runs/ent-s"$N"/evaluated/*.pt > /tmp/ent-fly-s"$N".out 2>&1
  echo "seed $N fly rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
done
echo "done $(date -u +%T)" >> "$LOG"

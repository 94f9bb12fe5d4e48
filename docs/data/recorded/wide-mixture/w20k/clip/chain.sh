#!/usr/bin/env bash
# The runs of ../../PREREGISTERED-clip.md, one after the other (run from the repository root;
# writes chain.log beside this file). A seed is not started after 14:05 UTC.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/clip
LOG=$HERE/chain.log
export OMP_NUM_THREADS=1
for N in 0 2 3 1 4; do
  if [ "$(date -u +%H%M)" \> "1405" ]; then echo "seed $N not run (after 14:05) $(date -u +%T)" >> "$LOG"; continue; fi
  echo "seed $N start $(date -u +%T)" >> "$LOG"
  s=$(date +%s)
  .venv/bin/deconflict train --mixture docs/data/recorded/wide-mixture/wide.toml --dcb-method milp \
    --detection forward --episodes 20000 --pool-size 540 --eval-episodes 54 --heldout-episodes 10 \
    --anneal-lr --ppo vf_coef=0.1 --ppo anneal_clip=true \
    --keep-evaluated --seed "$N" --out /tmp/runs/clip-s"$N" > /tmp/clip-s"$N".out 2>&1
  echo "seed $N rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
  s=$(date +%s)
  .venv/bin/python $HERE/../noise/fly.py /tmp/runs/clip-s"$N"/config.json 10 80000 \
    $HERE/curve-s"$N".csv /tmp/runs/clip-s"$N"/evaluated/*.pt > /tmp/clip-fly-s"$N".out 2>&1
  echo "seed $N fly rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
done
echo "done $(date -u +%T)" >> "$LOG"

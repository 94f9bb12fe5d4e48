#!/usr/bin/env bash
# The flights of ../../PREREGISTERED-perturb.md, one seed after the other (run from the
# repository root; writes chain.log and perturb-sN.csv beside this file).
set -u
HERE=docs/data/recorded/wide-mixture/w20k/perturb
LOG=$HERE/chain.log
export OMP_NUM_THREADS=1
for N in 0 2 3 1; do
  echo "seed $N start $(date -u +%T)" >> "$LOG"
  s=$(date +%s)
  .venv/bin/python $HERE/perturb.py docs/data/recorded/wide-mixture/w20k/seed-"$N"/config.json \
    /tmp/runs/ema-s"$N"/last.pt $HERE/perturb-s"$N".csv 0.001,0.003,0.01,0.03 16 selection,80000 \
    > /tmp/perturb-s"$N".out 2>&1
  echo "seed $N rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
done
echo "done $(date -u +%T)" >> "$LOG"

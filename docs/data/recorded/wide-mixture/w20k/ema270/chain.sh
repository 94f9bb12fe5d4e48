#!/usr/bin/env bash
# The flights and the run of ../../PREREGISTERED-ema270.md, one after the other (run from the
# repository root; writes chain.log beside this file). No step starts after 16:05 UTC.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/ema270
FLY=$HERE/../noise/fly.py
LOG=$HERE/chain.log
export OMP_NUM_THREADS=1
late() { [ "$(date -u +%H%M)" \> "1604" ] && echo "$1 not run (after 16:05) $(date -u +%T)" >> "$LOG"; }
step() {  # NAME COMMAND...: run it, log its rc and wall time
  local name=$1; shift
  late "$name" && return
  echo "$name start $(date -u +%T)" >> "$LOG"
  local s; s=$(date +%s)
  "$@" > /tmp/ema270-"${name// /-}".out 2>&1
  echo "$name rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
}
# 1. the average runs' kept models on their own 270-table selection sets (root 10000 + N)
for N in 0 2 3 1; do
  step "seed $N sel fly" .venv/bin/python $FLY /tmp/runs/ema-s$N/config.json 10 1000$N \
    $HERE/sel-s$N.csv /tmp/runs/ema-s$N/evaluated/*.pt
done
# 2. seed 4: the command itself, then its kept models on root 80000 and on its own selection set
step "seed 4 train" .venv/bin/deconflict train --mixture docs/data/recorded/wide-mixture/wide.toml \
  --dcb-method milp --detection forward --episodes 20000 --pool-size 540 --eval-episodes 270 \
  --heldout-episodes 10 --anneal-lr --ppo vf_coef=0.1 --ppo ema_decay=0.98 --keep-evaluated \
  --seed 4 --out /tmp/runs/ema270-s4
step "seed 4 fresh fly" .venv/bin/python $FLY /tmp/runs/ema270-s4/config.json 10 80000 \
  $HERE/curve-s4.csv /tmp/runs/ema270-s4/evaluated/*.pt
step "seed 4 sel fly" .venv/bin/python $FLY /tmp/runs/ema270-s4/config.json 10 selection \
  $HERE/sel-s4.csv /tmp/runs/ema270-s4/evaluated/*.pt
# 3. seeds 0, 2, 3, 1: the run folder the command would have written, and its heldout.json
for N in 0 2 3 1; do
  step "seed $N rebuild" .venv/bin/python $HERE/study.py rebuild $N /tmp/runs/ema270-s$N
done
echo "done $(date -u +%T)" >> "$LOG"

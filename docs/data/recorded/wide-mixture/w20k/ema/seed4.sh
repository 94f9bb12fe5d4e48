#!/usr/bin/env bash
# seed 4 of PREREGISTERED-ema20k.md after chain.sh (addendum of 10:44): started only before 11:30
cd /work/main
HERE=docs/data/recorded/wide-mixture/w20k/ema
LOG=$HERE/chain.log
while ! grep -q "^done" "$LOG"; do sleep 10; done
if grep -q "seed 4 not run" "$LOG"; then
  if [ "$(date -u +%H%M)" \> "1129" ]; then echo "seed 4 not run by hand either (after 11:30) $(date -u +%T)" >> "$LOG"; exit 0; fi
  N=4; export OMP_NUM_THREADS=1
  echo "seed $N start by hand (addendum) $(date -u +%T)" >> "$LOG"
  s=$(date +%s)
  .venv/bin/deconflict train --mixture docs/data/recorded/wide-mixture/wide.toml --dcb-method milp \
    --detection forward --episodes 20000 --pool-size 540 --eval-episodes 54 --heldout-episodes 10 \
    --anneal-lr --ppo vf_coef=0.1 --ppo ema_decay=0.98 --keep-evaluated --seed "$N" \
    --out /tmp/runs/ema-s"$N" > /tmp/ema-s"$N".out 2>&1
  echo "seed $N rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
  s=$(date +%s)
  .venv/bin/python $HERE/../noise/fly.py /tmp/runs/ema-s"$N"/config.json 10 80000 \
    $HERE/curve-s"$N".csv /tmp/runs/ema-s"$N"/evaluated/*.pt > /tmp/ema-fly-s"$N".out 2>&1
  echo "seed $N fly rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
  echo "done $(date -u +%T)" >> "$LOG"
fi

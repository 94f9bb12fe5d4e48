#!/usr/bin/env bash
# The intervention of ../../PREREGISTERED-step.md (its addendum); run from the repository root.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/step
M=/tmp/runs/ema30k-s1/evaluated
export OMP_NUM_THREADS=1
echo "force start $(date -u +%T)" > $HERE/force.log
rm -f $HERE/force.csv
.venv/bin/python $HERE/force.py $M/../config.json 20 90000,90001,90002,90003 $HERE/flips.csv.gz $HERE/force.csv \
  $M/update-00859.pt=2 $M/update-00849.pt=1 $M/update-00859.pt=1 $M/update-00849.pt=2 >> $HERE/force.log 2>&1
echo "force rc $? $(date -u +%T)" >> $HERE/force.log

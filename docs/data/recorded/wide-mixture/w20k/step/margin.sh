#!/usr/bin/env bash
# After explain.sh (not registered): the policy at the input most flips share, every kept model.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/step
M=/tmp/runs/ema30k-s1/evaluated
export OMP_NUM_THREADS=1
LINE=()
for a in 0.125 0.25 0.375 0.5 0.625 0.75 0.875; do LINE+=("$M/update-00849.pt@$a@$M/update-00859.pt"); done
.venv/bin/python $HERE/margin.py $HERE/flips.csv.gz $HERE/margin.csv $(ls $M/update-*.pt | sort) "${LINE[@]}"

#!/usr/bin/env bash
# ../../PREREGISTERED-departure.md; run from the repository root.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/departure
R=/tmp/runs
export OMP_NUM_THREADS=1
PY=.venv/bin/python
echo "start $(date -u +%T)" > $HERE/run.log
$PY $HERE/inputs.py $R/ema30k-s1/config.json 90000 20 $R/ema30k-s1/evaluated/update-00849.pt $HERE/inputs.csv >> $HERE/run.log 2>&1
echo "inputs rc $? $(date -u +%T)" >> $HERE/run.log
$PY $HERE/greedy.py $HERE/inputs.csv /tmp/departure-greedy.csv $R/clip-s0 $R/clip-s2 $R/ema-s0 $R/ema-s1 $R/ema-s2 $R/ema-s3 \
  $R/ema270-s4 $R/ema95-s2 $R/ent-s0 $R/kl-s0 $R/ema30k-s0 $R/ema30k-s1 $R/ema30k-s2 $R/ema30k-s3 $R/ema30k-s4 >> $HERE/run.log 2>&1
echo "greedy rc $? $(date -u +%T)" >> $HERE/run.log
gzip -9 -n -c /tmp/departure-greedy.csv > $HERE/greedy.csv.gz
echo "done $(date -u +%T)" >> $HERE/run.log

#!/usr/bin/env bash
# After run.sh (not registered): which decisions the cliff flips, and whose NMACs it adds.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/step
M=/tmp/runs/ema30k-s1/evaluated
export OMP_NUM_THREADS=1
PY=.venv/bin/python
A=$M/update-00849.pt@0.25@$M/update-00859.pt
B=$M/update-00849.pt@0.375@$M/update-00859.pt
LOG=$HERE/explain.log
echo "explain start $(date -u +%T)" > $LOG
$PY $HERE/explain.py $M/../config.json 90000 20 /tmp/step-flips.csv "$B" "$A" >> $LOG 2>&1
echo "explain rc $? $(date -u +%T)" >> $LOG
gzip -9 -n -c /tmp/step-flips.csv > $HERE/flips.csv.gz
$PY $HERE/pairs.py $M/../config.json 90000 20 $HERE/encounters.csv $M/update-00849.pt "$A" "$B" $M/update-00859.pt >> $LOG 2>&1
echo "encounters rc $? $(date -u +%T)" >> $LOG

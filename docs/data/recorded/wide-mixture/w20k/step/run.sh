#!/usr/bin/env bash
# The flights of ../../PREREGISTERED-step.md; run from the repository root, alone on the machine.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/step
M=/tmp/runs/ema30k-s1/evaluated
LOG=$HERE/run.log
export OMP_NUM_THREADS=1
PY=.venv/bin/python
echo "start $(date -u +%T)" >> "$LOG"
$PY $HERE/params.py $HERE/params.csv $(ls $M/update-*.pt | sort) >> "$LOG" 2>&1
rm -f /tmp/step-check.csv
$PY $HERE/probe.py $M/../config.json 10 10001 /tmp/step-check.csv $M/update-00849.pt $M/update-00859.pt >> "$LOG" 2>&1
if ! $PY -c "
import pandas as pd, sys
p = pd.read_csv('/tmp/step-check.csv').groupby('update')[['nmac_pair_steps', 'flight_hours']].sum()
got = (p['nmac_pair_steps'] / p['flight_hours']).to_dict()
want = {849: 0.213872, 859: 0.311307}
print('check', got)
sys.exit(0 if all(abs(got[k] / v - 1) < 5e-6 for k, v in want.items()) else 1)
" >> "$LOG" 2>&1; then echo "check failed $(date -u +%T)" >> "$LOG"; exit 1; fi
MODELS=()
ROWS=(699 789 799 809 819 829 839 849 859 869 879 889 899 909 919 929 937)
for i in "${!ROWS[@]}"; do
  f=$M/update-$(printf %05d "${ROWS[$i]}").pt
  if [ "$i" -ge 1 ] && [ "$i" -lt 16 ]; then
    f="$f=$M/update-$(printf %05d "${ROWS[$((i + 1))]}").pt"
  fi
  MODELS+=("$f")
done
for a in 0.125 0.25 0.375 0.5 0.625 0.75 0.875; do MODELS+=("$M/update-00849.pt@$a@$M/update-00859.pt"); done
rm -f /tmp/step-probe.csv
s=$(date +%s)
$PY $HERE/probe.py $M/../config.json 20 90000,90001,90002,90003 /tmp/step-probe.csv "${MODELS[@]}" >> "$LOG" 2>&1
echo "probe rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> "$LOG"
gzip -9 -n -c /tmp/step-probe.csv > $HERE/probe.csv.gz
echo "done $(date -u +%T)" >> "$LOG"

#!/usr/bin/env bash
# ../../PREREGISTERED-spaced.md; run from the repository root, alone on the machine.
set -u
HERE=docs/data/recorded/wide-mixture/w20k/spaced
R=/tmp/runs
export OMP_NUM_THREADS=1
PY=.venv/bin/python
OUT=/tmp/spaced-flights.csv
rm -f $OUT
echo "start $(date -u +%T)" > $HERE/run.log
s=$(date +%s)
$PY $HERE/plan.py $R/ema30k-s0/config.json 10 80000 11 2 $HERE/plans.csv.gz > /tmp/spaced-plan.out 2>&1
echo "plan rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> $HERE/run.log
for N in 0 1 2 3 4; do
  best=$(printf '%05d' "$(awk -F, -v n="$N" '$1 == n {print $11}' $HERE/../ema30k/summary.csv)")
  extra=""
  if [ "$N" = 1 ]; then extra="standard:$R/ema30k-s1/evaluated/update-00849.pt standard:$R/ema30k-s1/evaluated/update-00859.pt"; fi
  s=$(date +%s)
  $PY $HERE/fly.py $R/ema30k-s"$N"/config.json 10 80000 $HERE/plans.csv.gz $OUT \
    standard:$R/ema30k-s"$N"/evaluated/update-"$best".pt $extra \
    $(for f in $R/ema30k-s"$N"/evaluated/*.pt; do echo "spaced:$f"; done) > /tmp/spaced-fly-s"$N".out 2>&1
  echo "seed $N best $best fly rc $? wall $(( $(date +%s) - s )) $(date -u +%T)" >> $HERE/run.log
done
gzip -9 -n -c $OUT > $HERE/flights.csv.gz
echo "done $(date -u +%T)" >> $HERE/run.log

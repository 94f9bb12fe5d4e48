#!/usr/bin/env bash
# Spaced plans with and without tactical advisories, high demand on icm-paper-v1, seed 0, the
# default basis (docs/concepts.md, spacing section). Run from the repository root: the run
# folders go to /tmp/spacing-tactical; each one's summary.json and experiment.toml (replay it
# with `deconflict run`) are kept under flown/ here, and collect.py makes spacing_tactical.csv.
set -eu
HERE=docs/data/recorded/spacing-tactical
OUT=/tmp/spacing-tactical
export OMP_NUM_THREADS=1
rm -rf $OUT && mkdir -p $OUT
UNC="--departure-error normal:15 --speed-factor-sd 0.03"
run() {  # name, then simulate's options
  name=$1; shift
  .venv/bin/deconflict simulate --level high --seed 0 "$@" --out $OUT/"$name" > $OUT/"$name".out 2>&1
  echo "$name: $*" >> $OUT/commands.txt
}
for t in none rule marl; do
  run "s11-$t" --strategic heuristic --min-spacing 11 --tactical $t --runs auto --max-runs 600
  run "c7s11-$t" --strategic heuristic --capacity 7 --min-spacing 11 --tactical $t --runs auto --max-runs 600
  run "s11-unc-$t" --strategic heuristic --min-spacing 11 $UNC --tactical $t --runs 30
  run "c7s11-unc-$t" --strategic heuristic --capacity 7 --min-spacing 11 $UNC --tactical $t --runs 30
done
run "s11-marlc7" --strategic heuristic --min-spacing 11 --tactical marl --model marl-c7 --runs auto --max-runs 600
run "s11-unc-marlc7" --strategic heuristic --min-spacing 11 $UNC --tactical marl --model marl-c7 --runs 30
for d in $OUT/*/; do n=$(basename "$d"); mkdir -p $HERE/flown/"$n"; cp "$d"/summary.json "$d"/experiment.toml $HERE/flown/"$n"/; done
cp $OUT/commands.txt $HERE/flown/commands.txt
.venv/bin/python $HERE/collect.py $HERE/flown $HERE/spacing_tactical.csv

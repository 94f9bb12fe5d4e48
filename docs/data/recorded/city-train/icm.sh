#!/bin/bash
# The city fine-tune back on the paper's network: marl-c7 and marl-city on icm-paper-v1, high
# demand, 30 runs of root seed 31337, MILP DCB at C = 7 and without DCB.
#   icm.sh > icm-paper.csv
set -euo pipefail
DC="${DC:-deconflict}"
OUT="$(mktemp -d)"
echo "model,dcb,runs,mac_est_per_100k_fh,mac_est_upper95_per_100k_fh,tls_verdict,nmac_per_fh,airborne_delay_s"
for m in marl-c7 marl-city; do
  for dcb in milp-c7 none; do
    if [ $dcb = none ]; then opts="--strategic separation"; else opts="--strategic milp --capacity 7"; fi
    $DC simulate --level high $opts --tactical marl --model $m --runs 30 --seed 31337 --json \
      --out "$OUT/$m-$dcb" | python3 -c "
import json,sys; d=json.loads(sys.stdin.read())
print(','.join(str(x) for x in ['$m','$dcb',d['runs'],d['mac_est_per_100k_fh'],d['mac_est_upper95_per_100k_fh'],d['tls_verdict'],d['nmac_per_fh'],d['airborne_delay_s']]))"
  done
done
rm -rf "$OUT"

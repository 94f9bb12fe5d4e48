"""The goals table of "one policy for every condition" from eval.sh's folders.

    python summary.py OUTDIR NAME [OUTDIR NAME ...] > goals.csv

One row per (policy, goal point): the TLS points of the capacity sweeps (C = 1..11 at each
level; the verdict on the default basis, 30 runs), and the no-DCB points (the policy's
estimated MACs against no intervention on the same tables, and their ratio).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

rows = []
args = sys.argv[1:]
for out, name in zip(args[::2], args[1::2], strict=True):
    for level in ("low", "medium", "high"):
        sweep = pd.read_csv(Path(out) / f"sweep-{name}-{level}" / "capacity_sweep.csv")
        sweep = sweep[sweep["basis"] == "default"]
        for r in sweep.itertuples():
            rows.append(
                {
                    "policy": name,
                    "goal": "TLS with MILP DCB",
                    "scenario": "icm-paper-v1",
                    "level": level,
                    "capacity": int(r.capacity),
                    "mac_est_per_100k_fh": r.mac_est_per_100k_fh,
                    "upper95": r.mac_est_upper95_per_100k_fh,
                    "verdict": r.tls_verdict,
                    "none_mac_est_per_100k_fh": float("nan"),
                    "risk_ratio": float("nan"),
                    "airborne_delay_s": r.airborne_delay_s,
                }
            )
    nodcb = pd.read_csv(Path(out) / f"no-dcb-{name}.csv")
    for (scenario, level), g in nodcb.groupby(["scenario", "level"], sort=False):
        none = g[g["method"] == "none"].iloc[0]
        pol = g[g["method"] == name].iloc[0]
        rows.append(
            {
                "policy": name,
                "goal": "no DCB, half of none" if scenario != "dfw-city-v1" else "no DCB, untrained network",
                "scenario": scenario,
                "level": level,
                "capacity": "none",
                "mac_est_per_100k_fh": pol["mac_est_per_100k_fh"],
                "upper95": pol["mac_est_upper95_per_100k_fh"],
                "verdict": pol["tls_verdict"],
                "none_mac_est_per_100k_fh": none["mac_est_per_100k_fh"],
                "risk_ratio": pol["mac_est_per_100k_fh"] / none["mac_est_per_100k_fh"],
                "airborne_delay_s": pol["airborne_delay_s"],
            }
        )
pd.DataFrame(rows).to_csv(sys.stdout, index=False, float_format="%.4g")

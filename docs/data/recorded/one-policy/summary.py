"""The goals table of "one policy for every condition" from eval.sh's folders.

    python summary.py OUTDIR NAME [OUTDIR NAME ...] > goals.csv
    python summary.py --compact goals.csv > ../one_policy_goals.csv   # the docs' table

One row per (policy, goal point): the TLS points of the capacity sweeps (C = 1..11 at each
level; the verdict on the default basis, 30 runs), and the no-DCB points (the policy's
estimated MACs against no intervention on the same tables, and their ratio). Which networks
count as trained depends on the policy: marl-c7 saw only icm-paper-v1, the mixture runs also
merges-v1 and crossings-v1; no policy saw dfw-city-v1.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd


def compact(goals: pd.DataFrame) -> pd.DataFrame:
    """One column per policy: the capacities failing the TLS per level, and each no-DCB point."""
    rows = []
    for policy, d in goals.groupby("policy", sort=False):
        row = {"policy": policy}
        tls = d[d["goal"] == "TLS with MILP DCB"]
        for level in ("low", "medium", "high"):
            x = tls[tls["level"] == level]
            fails = [
                str(c) for c, v in zip(x["capacity"], x["verdict"], strict=True) if v == "fails"
            ]
            key = f"C = 1..11, {level}: fails at C (largest est. MAC)"
            row[key] = f"{', '.join(fails) or 'none'} ({x['mac_est_per_100k_fh'].max():.1f})"
        for r in d[d["goal"] != "TLS with MILP DCB"].itertuples():
            where = f"icm {r.level}" if r.scenario == "icm-paper-v1" else r.scenario
            key = f"no DCB {where}: est. MAC (risk ratio)"
            row[key] = f"{r.mac_est_per_100k_fh:.1f} ({r.risk_ratio:.3f})"
        rows.append(row)
    out = pd.DataFrame(rows).set_index("policy").T.reset_index()
    return out.rename(columns={"index": "goal point (30 runs, root seed 31337; city 3 runs)"})


if sys.argv[1:2] == ["--compact"]:
    compact(pd.read_csv(sys.argv[2])).to_csv(sys.stdout, index=False)
    sys.exit(0)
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
                "goal": "no DCB, against none on the same tables",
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

"""The recheck's points beside the two earlier table sets (run from this folder).

    python points.py > points.csv

One row per (policy, demand level, capacity C = 7..11) and table set, MILP DCB, MARL, default
basis: eval.sh (root seed 31337, 30 runs; ``../../one-policy/goals.csv``), the reproduction
(root seed 0, 30 runs, high demand only; ``reproduce-root0-POLICY.csv``, the reproduction with
that policy as the default) and the recheck (root seed 4242, 60 runs; ``sweep-POLICY-LEVEL.csv``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
POLICIES = ("marl-wide", "marl-c7")
CAPS = range(7, 12)


def sweep_rows(path: Path, policy: str, level: str, tables: str) -> list[dict[str, object]]:
    d = pd.read_csv(path)
    d = d[(d["basis"] == "default") & (d["tactical"] == "marl") & d["capacity"].isin(CAPS)]
    return [
        {
            "policy": policy,
            "level": level,
            "capacity": int(r.capacity),
            "tables": tables,
            "runs": int(r.runs),
            "mac_est_per_100k_fh": r.mac_est_per_100k_fh,
            "upper95": r.mac_est_upper95_per_100k_fh,
            "verdict": r.tls_verdict,
        }
        for r in d.itertuples()
    ]


rows: list[dict[str, object]] = []
goals = pd.read_csv(HERE.parent.parent / "one-policy" / "goals.csv")
goals = goals[goals["goal"] == "TLS with MILP DCB"]
for policy in POLICIES:
    for level in ("medium", "high"):
        g = goals[(goals["policy"] == policy) & (goals["level"] == level)]
        for r in g.itertuples():
            if int(r.capacity) in CAPS:
                rows.append(
                    {
                        "policy": policy,
                        "level": level,
                        "capacity": int(r.capacity),
                        "tables": "eval.sh, root 31337",
                        "runs": 30,
                        "mac_est_per_100k_fh": r.mac_est_per_100k_fh,
                        "upper95": r.upper95,
                        "verdict": r.verdict,
                    }
                )
        if level == "high":
            rows += sweep_rows(
                HERE / f"reproduce-root0-{policy}.csv", policy, level, "reproduce, root 0"
            )
        rows += sweep_rows(
            HERE / f"sweep-{policy}-{level}.csv", policy, level, "recheck, root 4242"
        )
pd.DataFrame(rows).to_csv(sys.stdout, index=False)

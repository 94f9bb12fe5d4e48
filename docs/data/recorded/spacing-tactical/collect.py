"""One row per run folder of ``run.sh``: the plan, the tactical method, the uncertainty, and
what ``summary.json`` says (default basis: estimated MACs per 1e5 fh with the pooled one-sided
95 % bounds and the TLS verdict, NMAC encounters per fh, mean ground and airborne delay); each run's
command is in ``run.sh``.

    python collect.py RUNS_DIR OUT.csv
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd


def row(name: str, summary: dict) -> dict:
    plan = "C = 7 and 11 s spacing" if name.startswith("c7s11") else "11 s spacing"
    tactical = name.rsplit("-", 1)[1]
    tactical = {"marl": "MARL (marl-wide)", "marlc7": "MARL (marl-c7)"}.get(tactical, tactical)
    return {
        "plan (heuristic)": plan,
        "tactical": tactical,
        "uncertainty": "σ = 15 s, 3 %" if "-unc-" in name else "none",
        "runs": int(summary["runs"]),
        "est. MAC / 1e5 fh (pooled)": round(summary["mac_est_pooled_per_100k_fh"], 3),
        "95 % bounds": f"{summary['mac_est_lower95_per_100k_fh']:.3g}–"
        f"{summary['mac_est_upper95_per_100k_fh']:.3g}",
        "TLS": summary["tls_verdict"],
        "NMAC encounters / fh": round(summary["nmac_encounters_per_fh"], 4),
        "ground delay (s)": round(summary["ground_delay_s"], 1),
        "airborne delay (s)": round(summary["airborne_delay_s"], 1),
    }


def main() -> None:
    runs, out = Path(sys.argv[1]), Path(sys.argv[2])
    rows = []
    for line in (runs / "commands.txt").read_text(encoding="utf-8").splitlines():
        name = line.split(": ", 1)[0]
        summary = json.loads((runs / name / "summary.json").read_text(encoding="utf-8"))
        rows.append(row(name, summary))
    table = pd.DataFrame(rows).sort_values(["uncertainty", "plan (heuristic)"], kind="stable")
    table.to_csv(out, index=False)


if __name__ == "__main__":
    main()

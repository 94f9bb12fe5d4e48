"""One row per (training command, seed) of the 5-seed remedy runs, and a row per command.

    python summary.py LABEL=RUN_FOLDER [LABEL=RUN_FOLDER ...] > remedies5.csv

Each RUN_FOLDER is a `deconflict train ... --seeds 5` folder (seed-<k>/ with heldout.json and
log.csv). Columns: the held-out estimated MACs per 1e5 fh at C = 7 (MILP DCB, high demand) with
the upper 95 % bound and the verdict, the no-DCB risk ratio to no intervention on the same
tables, the queue episode (updates with more than half of the sampled actions slowing down),
the update that best.pt is, and the minutes its PPO updates took (timing.csv: rollouts and
updates, without planning the tables or the evaluations; machine shared by the runs). The `all`
row of a command gives medians, the largest upper bound and risk ratio, and the counts of
seeds that meet the TLS, queued and are at a risk ratio of at most 0.2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

from deconflict.rl.stability import stability


def seed_rows(label: str, run: Path) -> list[dict[str, object]]:
    rows = []
    for folder in sorted(run.glob("seed-*"), key=lambda p: int(p.name.split("-")[1])):
        if not (folder / "heldout.json").is_file():
            continue
        report = json.loads((folder / "heldout.json").read_text(encoding="utf-8"))
        dcb, none = report["conditions"]
        log = pd.read_csv(folder / "log.csv")
        test = stability(log)
        rows.append(
            {
                "command": label,
                "seed": folder.name.split("-")[1],
                "C7_mac_est": dcb["marl"]["mac_est_per_100k_fh"],
                "C7_upper95": dcb["marl"]["mac_est_upper95_per_100k_fh"],
                "C7_verdict": dcb["marl"]["tls_verdict"],
                "noDCB_mac_est": none["marl"]["mac_est_per_100k_fh"],
                "noDCB_risk_ratio": none["risk_ratio"],
                "noDCB_airborne_delay_s": none["marl"]["airborne_delay_s"],
                "queue_updates": test.get("queue_updates"),
                "peak_slow_share": test.get("peak_slow_share"),
                "risk_ratio_le_0.2": "yes" if none["risk_ratio"] <= 0.2 else "no",
                "best_at_update": report["chosen_after_updates"],
                "updates_min": pd.read_csv(folder / "timing.csv")["wall_s"].sum() / 60,
            }
        )
    return rows


def main() -> None:
    rows: list[dict[str, object]] = []
    for arg in sys.argv[1:]:
        label, _, folder = arg.rpartition("=")
        seeds = seed_rows(label, Path(folder))
        rows += seeds
        d = pd.DataFrame(seeds)
        verdicts = d["C7_verdict"].value_counts()
        rows.append(
            {
                "command": label,
                "seed": "all",
                "C7_mac_est": d["C7_mac_est"].median(),
                "C7_upper95": d["C7_upper95"].max(),
                "C7_verdict": f"{verdicts.get('meets', 0)} meet, {verdicts.get('fails', 0)} fail",
                "noDCB_mac_est": d["noDCB_mac_est"].median(),
                "noDCB_risk_ratio": d["noDCB_risk_ratio"].max(),
                "noDCB_airborne_delay_s": d["noDCB_airborne_delay_s"].median(),
                "queue_updates": f"{(d['queue_updates'] > 0).sum()} of {len(d)} queued",
                "peak_slow_share": d["peak_slow_share"].max(),
                "risk_ratio_le_0.2": f"{(d['noDCB_risk_ratio'] <= 0.2).sum()} of {len(d)}",
                "best_at_update": d["best_at_update"].median(),
                "updates_min": d["updates_min"].median(),
            }
        )
    pd.DataFrame(rows).to_csv(sys.stdout, index=False, float_format="%.4g")


if __name__ == "__main__":
    main()

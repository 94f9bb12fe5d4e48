"""The 20,000-episode runs of the shipped recipe side by side (``PREREGISTERED-20k.md``).

    python summary.py runs.log seed-0 [seed-1 ...] > summary.csv

Each SEED folder holds a run's ``heldout.json`` and ``timing.csv``; ``runs.log`` is the runner's
log, one ``seed N rc 0 wall SECONDS`` line per finished run (the whole ``train`` command). One
row per seed: its no-collapse summary (``heldout.json``'s ``stability``: the best selection
NMAC/fh, its update, the largest later value, their ratio, the later evaluations above twice the
best), the wall time, and what ``heldout.json`` reports on its 10 held-out tables per condition
(decides nothing): the estimate and verdict at MILP C = 7 at high demand on ``icm-paper-v1``,
its no-DCB risk ratio at high demand, and how many conditions' verdicts fail the TLS.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pandas as pd


def walls(log: Path) -> dict[int, float]:
    """Wall time of every finished run in the runner's log [s]."""
    found = re.findall(r"seed (\d+) rc 0 wall ([\d.]+)", log.read_text(encoding="utf-8"))
    return {int(seed): float(wall) for seed, wall in found}


def seed_row(folder: Path, wall: dict[int, float]) -> dict[str, object]:
    report = json.loads((folder / "heldout.json").read_text(encoding="utf-8"))
    seed = int(re.findall(r"\d+", folder.name)[-1])  # seed-N, or any name ending in N
    s = report["stability"]
    cond = {c["name"]: c for c in report["conditions"]}
    c7 = cond["icm-paper-v1 C=7 high beta"]["marl"]
    failing = sum(c["marl"]["tls_verdict"] == "fails" for c in cond.values())
    return {
        "seed": seed,
        "best_selection_nmac_per_fh": s["best_nmac_per_fh"],
        "best_at_update": s["best_at_update"],
        "max_after_best": s["max_after_best"],
        "later_over_best": s["ratio_after_best"],
        "evaluations_after_best": s["evaluations_after_best"],
        "above_twice_best": s["above_twice_best"],
        "keeps_rule": not s["collapsed"],
        "queue_updates": s["queue_updates"],
        "train_wall_s": wall.get(seed, float("nan")),
        "update_wall_s": float(pd.read_csv(folder / "timing.csv")["wall_s"].sum()),
        "heldout_c7_high_mac_est": c7["mac_est_per_100k_fh"],
        "heldout_c7_high_verdict": c7["tls_verdict"],
        "heldout_icm_high_no_dcb_risk_ratio": cond["icm-paper-v1 no-DCB high beta"]["risk_ratio"],
        "heldout_conditions_failing": failing,
        "heldout_conditions": len(cond),
    }


def main() -> None:
    wall = walls(Path(sys.argv[1]))
    rows = [seed_row(Path(arg), wall) for arg in sys.argv[2:]]
    pd.DataFrame(rows).to_csv(sys.stdout, index=False)


if __name__ == "__main__":
    main()

"""The wide-mixture command's seeds side by side, from their eval.sh folders and run folders.

    python summary.py SEED:EVALDIR:RUNDIR [SEED:EVALDIR:RUNDIR ...] > seeds.csv

EVALDIR holds eval.sh's output (``sweep-LEVEL.csv`` and ``no-dcb-NAME.csv``, as in ``eval/``
here), RUNDIR the run's ``heldout.json`` and ``timing.csv``. One row per seed: the capacity
points failing the TLS (of 33, default basis, 30 runs each), the point at C = 7 at high demand,
the no-DCB risk ratio on each network (the policy's estimated MACs over no intervention's on the
same tables), the training's queue updates, its selection ratio (largest later / best) and
the wall time of its updates (``timing.csv``: without the selection evaluations and held-out
runs).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

WHERE = {
    ("icm-paper-v1", "low"): "icm_low",
    ("icm-paper-v1", "medium"): "icm_medium",
    ("icm-paper-v1", "high"): "icm_high",
    ("merges-v1", "high"): "merges",
    ("crossings-v1", "high"): "crossings",
    ("dfw-city-v1", "high"): "city",
}


def seed_row(seed: str, evaldir: Path, rundir: Path) -> dict[str, object]:
    row: dict[str, object] = {"seed": int(seed)}
    fails = []
    for level in ("low", "medium", "high"):
        sweep = pd.read_csv(evaldir / f"sweep-{level}.csv")
        sweep = sweep[sweep["basis"] == "default"]
        verdicts = zip(sweep["capacity"], sweep["tls_verdict"], strict=True)
        fails += [f"{level} {int(c)}" for c, v in verdicts if v == "fails"]
        if level == "high":
            c7 = sweep[sweep["capacity"] == 7].iloc[0]
            row["c7_high_mac_est"] = c7["mac_est_per_100k_fh"]
            row["c7_high_upper95"] = c7["mac_est_upper95_per_100k_fh"]
            row["c7_high_verdict"] = c7["tls_verdict"]
    row["capacity_points_failing"] = len(fails)
    row["failing_at"] = "; ".join(fails)
    (nodcb,) = evaldir.glob("no-dcb-*.csv")
    table = pd.read_csv(nodcb)
    for (scenario, level), g in table.groupby(["scenario", "level"], sort=False):
        none = g[g["method"] == "none"]["mac_est_per_100k_fh"].iloc[0]
        pol = g[g["method"] != "none"]["mac_est_per_100k_fh"].iloc[0]
        row[f"risk_ratio_{WHERE[(scenario, level)]}"] = pol / none
    stability = json.loads((rundir / "heldout.json").read_text())["stability"]
    row["queue_updates"] = stability["queue_updates"]
    row["peak_slow_share"] = stability["peak_slow_share"]
    row["best_selection_nmac_per_fh"] = stability["best_nmac_per_fh"]
    row["later_over_best"] = stability["ratio_after_best"]
    row["update_wall_s"] = pd.read_csv(rundir / "timing.csv")["wall_s"].sum()
    return row


rows = [seed_row(s, Path(e), Path(r)) for s, e, r in (a.split(":") for a in sys.argv[1:])]
pd.DataFrame(rows).to_csv(sys.stdout, index=False)

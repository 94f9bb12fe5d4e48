"""The EMA test's table: per seed, the no-collapse numbers of both runs and the held-out goals.

    python compare.py RAW_RUN EMA_RUN > summary.csv

RAW_RUN and EMA_RUN are `deconflict train ... --seeds 5` folders of one command and seeds,
without and with `--ppo ema_decay`. Per seed and run: the best selection NMAC/fh, the update
of it, the largest later value over the best (`ratio_after_best`; at most 2 is the goal), and
the held-out estimated MACs at C = 7 (verdict) and the no-DCB risk ratio of `best.pt`. The check
`training_identical` says whether every training column of the two logs is equal (only the
selection columns may differ: the average is flown, never trained).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

from deconflict.rl.stability import stability

SELECTION = ("eval_nmac_per_fh", "eval_lowc_per_fh", "eval_airborne_delay_s", "eval_score")


def run_row(folder: Path) -> dict[str, object]:
    log = pd.read_csv(folder / "log.csv")
    test = stability(log)
    report = json.loads((folder / "heldout.json").read_text(encoding="utf-8"))
    dcb, none = report["conditions"]
    return {
        "best_nmac_per_fh": test["best_nmac_per_fh"],
        "best_at_update": test["best_at_update"],
        "ratio_after_best": test["ratio_after_best"],
        "C7_mac_est": dcb["marl"]["mac_est_per_100k_fh"],
        "C7_verdict": dcb["marl"]["tls_verdict"],
        "noDCB_risk_ratio": none["risk_ratio"],
    }


raw_run, ema_run = (Path(a) for a in sys.argv[1:3])
rows = []
for ema in sorted(ema_run.glob("seed-*"), key=lambda p: int(p.name.split("-")[1])):
    raw = raw_run / ema.name
    a, b = pd.read_csv(raw / "log.csv"), pd.read_csv(ema / "log.csv")
    training = [c for c in a.columns if c not in (*SELECTION, "best_score")]
    same = a.shape == b.shape and a[training].equals(b[training])
    row: dict[str, object] = {"seed": ema.name.split("-")[1], "training_identical": same}
    for name, folder in (("raw", raw), ("ema", ema)):
        row.update({f"{name}_{k}": v for k, v in run_row(folder).items()})
    rows.append(row)
pd.DataFrame(rows).to_csv(sys.stdout, index=False, float_format="%.4g")

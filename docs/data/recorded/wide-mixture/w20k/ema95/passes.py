"""Whether a seed of ``../../PREREGISTERED-ema95.md`` (or of a study folder of the same layout,
``../ema30k``) passes test 1 and the guard (exit 0) or not (exit 1), read from its run folder
``/tmp/runs/<study>-sN`` and its flight on root 80000 (``<study>/curve-sN.csv``).

    python passes.py N [STUDY]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
RAW_BEST_FRESH = {0: 0.211, 1: 0.394, 2: 0.225, 3: 0.218, 4: 0.185}
"""The raw runs' ``best.pt`` on root 80000, as the pre-registration states the guard."""


def passes(seed: int, study: Path = HERE, runs: Path = Path("/tmp/runs")) -> dict[str, object]:
    run = runs / f"{study.name}-s{seed}"
    held = json.loads((run / "heldout.json").read_text(encoding="utf-8"))
    cond = {c["name"]: c for c in held["conditions"]}
    no_dcb = cond["icm-paper-v1 no-DCB high beta"]["risk_ratio"]
    fresh = pd.read_csv(study / f"curve-s{seed}.csv")
    chosen = held["chosen_after_updates"]  # a model's update count, as fly.py's rows give it
    best_pt = float(fresh.loc[fresh["update"] == chosen, "eval_nmac_per_fh"].iloc[0])
    out = {
        "seed": seed,
        "keeps_rule": not held["stability"]["collapsed"],
        "ratio_after_best": held["stability"]["ratio_after_best"],
        "no_dcb_risk_ratio": no_dcb,
        "best_pt_fresh270": best_pt,
        "best_pt_limit": 1.5 * RAW_BEST_FRESH[seed],
    }
    out["passes"] = bool(out["keeps_rule"] and no_dcb <= 0.2 and best_pt <= out["best_pt_limit"])
    return out


if __name__ == "__main__":
    result = passes(int(sys.argv[1]), Path(sys.argv[2]) if len(sys.argv) > 2 else HERE)
    print(f"passes.py {result}")
    sys.exit(0 if result["passes"] else 1)

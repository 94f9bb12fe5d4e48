"""Which update would each selection rule keep, and how does that update do held out?

    python rules.py RUN_FOLDER OUT_PREFIX     # writes OUT_PREFIX.csv and OUT_PREFIX-summary.csv

RUN_FOLDER is a `deconflict train ... --seeds N --selection-capacity 7,none --keep-evaluated`
folder: each seed-<k>/ holds eval.csv (the selection tables' NMAC intervals, LoWC intervals and
NMAC encounters per flight hour, for C = 7 and for no DCB, at every evaluation), log.csv (the
same pooled over both) and evaluated/update-<u>.pt (the model of every evaluated update).

Each rule is a selection score read off those selection rows only; the update with the lowest
score (the first one on a tie, as the trainer keeps it) is then flown on the run's held-out
tables (`deconflict.rl.heldout.heldout_report`: the same tables, basis and verdicts as
heldout.json), which took no part in any rule. Rule `C=7 intervals` is the shipped command's
own rule: its selection tables are this run's C = 7 rows. Rule `last` is the last update.

OUT_PREFIX.csv has one row per (rule, seed); OUT_PREFIX-summary.csv one row per rule: medians,
the largest upper bound at C = 7 and the largest risk ratio without DCB, and the counts of seeds
failing the TLS at C = 7 and of seeds with a risk ratio of at most 0.2. Takes about 20 s per
distinct update on one core.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import pandas as pd

from deconflict.airspace import load_scenario
from deconflict.rl.heldout import heldout_report
from deconflict.rl.model import load_model
from deconflict.rl.train_config import TrainConfig

LOWC_WEIGHT = 1e-3
"""LoWC intervals' weight in every selection score, as in the trainer."""

C7_CAP = 0.025
"""Rule `C=7-capped no-DCB encounters`: the most C = 7 selection NMAC encounters per flight
hour an update may have, about one encounter in the 32 C = 7 selection tables (~58 fh)."""

SMOOTH = 3
"""Rule `smoothed C=7+no-DCB encounters`: evaluations in its centred moving mean."""


def rule_scores(evals: pd.DataFrame, log: pd.DataFrame) -> dict[str, pd.Series]:
    """Each rule's selection score per evaluated update (index: log.csv's update)."""
    by = {name: part.set_index("update") for name, part in evals.groupby("name")}
    c7, none = by["C=7"], by["no-DCB"]
    pooled = log.dropna(subset=["eval_score"]).set_index("update")
    last = pd.Series(0.0, index=pooled.index)
    last.iloc[:-1] = 1.0
    encounters = {name: part["nmac_encounters_per_fh"] for name, part in by.items()}
    none_score = none["nmac_encounters_per_fh"] + LOWC_WEIGHT * none["lowc_per_fh"]
    capped = none_score.where(encounters["C=7"] <= C7_CAP)
    if capped.isna().all():  # no update under the cap: the run's own rule
        capped = pooled["eval_score"]
    return {
        "C=7 intervals": c7["nmac_per_fh"] + LOWC_WEIGHT * c7["lowc_per_fh"],
        "C=7 encounters": c7["nmac_encounters_per_fh"] + LOWC_WEIGHT * c7["lowc_per_fh"],
        "no-DCB encounters": none_score,
        "C=7+no-DCB intervals": pooled["eval_nmac_per_fh"]
        + LOWC_WEIGHT * pooled["eval_lowc_per_fh"],
        "C=7+no-DCB encounters": pooled["eval_score"],  # the run's own rule: best.pt
        "last": last,
        # rules added before the fresh seeds 5-9 were trained (PREREGISTERED.md)
        "smoothed C=7+no-DCB encounters": pooled["eval_score"]
        .rolling(SMOOTH, center=True, min_periods=1)
        .mean(),
        "C=7-capped no-DCB encounters": capped.fillna(float("inf")),
    }


def heldout_of(folder: Path, cfg: TrainConfig, update: int) -> dict[str, Any]:
    """Held-out numbers of the kept model of ``update``."""
    net, spec, _ = load_model(folder / "evaluated" / f"update-{update:05d}.pt")
    return heldout_report(net, spec, cfg, load_scenario(cfg.scenario))


def seed_rows(folder: Path) -> list[dict[str, Any]]:
    cfg = TrainConfig.from_json(json.loads((folder / "config.json").read_text())["train"])
    scores = rule_scores(pd.read_csv(folder / "eval.csv"), pd.read_csv(folder / "log.csv"))
    flown: dict[int, dict[str, Any]] = {}
    rows = []
    for rule, score in scores.items():
        update = int(score.idxmin())  # the first of equal lowest scores
        if update not in flown:
            flown[update] = heldout_of(folder, cfg, update)
        dcb, none = flown[update]["conditions"]
        rows.append(
            {
                "rule": rule,
                "seed": cfg.seed,
                "update": update,
                "selection_score": float("nan") if rule == "last" else float(score.loc[update]),
                "C7_mac_est": dcb["marl"]["mac_est_per_100k_fh"],
                "C7_upper95": dcb["marl"]["mac_est_upper95_per_100k_fh"],
                "C7_verdict": dcb["marl"]["tls_verdict"],
                "noDCB_mac_est": none["marl"]["mac_est_per_100k_fh"],
                "noDCB_risk_ratio": none["risk_ratio"],
                "noDCB_airborne_delay_s": none["marl"]["airborne_delay_s"],
            }
        )
    return rows


def main() -> None:
    run, prefix = Path(sys.argv[1]), sys.argv[2]
    rows: list[dict[str, Any]] = []
    for folder in sorted(run.glob("seed-*"), key=lambda p: int(p.name.split("-")[1])):
        rows += seed_rows(folder)
        print(f"{folder.name} done", file=sys.stderr)
    table = pd.DataFrame(rows)
    summary = []
    for rule, part in table.groupby("rule", sort=False):
        safe = part["noDCB_risk_ratio"] <= 0.2
        summary.append(
            {
                "rule": rule,
                "seeds": len(part),
                "C7_mac_est_median": part["C7_mac_est"].median(),
                "C7_upper95_max": part["C7_upper95"].max(),
                "C7_fails": int((part["C7_verdict"] == "fails").sum()),
                "noDCB_risk_ratio_median": part["noDCB_risk_ratio"].median(),
                "noDCB_risk_ratio_max": part["noDCB_risk_ratio"].max(),
                "noDCB_risk_ratio_le_0.2": int(safe.sum()),
                "noDCB_airborne_delay_s_median": part["noDCB_airborne_delay_s"].median(),
            }
        )
    table.to_csv(f"{prefix}.csv", index=False, float_format="%.4g")
    pd.DataFrame(summary).to_csv(f"{prefix}-summary.csv", index=False, float_format="%.4g")


if __name__ == "__main__":
    main()

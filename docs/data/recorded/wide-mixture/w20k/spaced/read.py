"""Read ``../../PREREGISTERED-spaced.md``: the five ``ema30k`` curves on the spaced plans
beside the standard ones.

    python read.py    # from anywhere: writes curves.csv, groups.csv, plans.csv, readings.csv

``curves.csv``: per seed and kept model, N (NMAC/fh pooled over the 270 tables) on the spaced
set, and on the standard set from ``../ema30k/curve-sN.csv``. ``groups.csv``: each seed's
``best.pt`` on both sets by condition group. ``plans.csv``: both plan sets by group (mean ground
delay, pairs per table passing a resource less than 1 s apart, the spaced MILP's statuses and
largest gap). ``readings.csv``: S1 per seed and its verdict, S2 and its verdict, the medians
of the jumps, and the standard flights' largest relative difference from the recorded curves.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from deconflict.airspace.scenarios import load_scenario
from deconflict.rl.stability import stability
from deconflict.rl.train_config import TrainConfig

HERE = Path(__file__).resolve().parent
W20K = HERE.parent
SEEDS = (0, 1, 2, 3, 4)
CONFIG = W20K / "ema30k" / "seed-0" / "config.json"
LATE_FROM = 469
"""The second half of the 938 updates (the jumps' reading)."""
STEP_AFTER, STEP_BEFORE = (860, 900), (810, 850)
"""S2: seed 1's updates after and before its step."""
STANDARD_STEP = 2.20
"""S2 on the standard curve, as the pre-registration states it."""
CLOSE_S = 1.0


def conditions() -> list:
    cfg = TrainConfig.from_json(json.loads(CONFIG.read_text(encoding="utf-8"))["train"])
    return list(cfg.mixture or ())


def group(cond) -> str:
    """The condition group of the readings."""
    if cond.scenario != "icm-paper-v1":
        return f"{cond.scenario} C={cond.capacity}" if cond.capacity else f"{cond.scenario} none"
    if cond.capacity is None:
        return "icm-paper-v1 none"
    return "icm-paper-v1 C=1-5" if cond.capacity <= 5 else "icm-paper-v1 C=7-11"


def pooled(rows: pd.DataFrame) -> float:
    return float(rows["nmac_pair_steps"].sum() / rows["flight_hours"].sum())


def standard_curve(seed: int) -> pd.Series:
    flown = pd.read_csv(W20K / "ema30k" / f"curve-s{seed}.csv")
    return flown.set_index("update")["eval_nmac_per_fh"].sort_index()


def rule(curve: pd.Series) -> dict:
    s = stability(pd.DataFrame({"update": curve.index, "eval_nmac_per_fh": curve.to_numpy()}))
    return {
        "ratio": s["ratio_after_best"],
        "keeps": not s["collapsed"],
        "best_at": s["best_at_update"],
    }


def jumps(curve: pd.Series) -> float:
    late = curve[curve.index >= LATE_FROM].to_numpy()
    return float(np.median(np.abs(np.diff(np.log(late)))))


def step(curve: pd.Series) -> float:
    return float(curve.loc[slice(*STEP_AFTER)].mean() / curve.loc[slice(*STEP_BEFORE)].mean())


def s1_verdict(keeping: int) -> str:
    if keeping == len(SEEDS):
        return "spacing removes the fresh-table failures"
    return "partly" if keeping > 3 else "no"


def s2_verdict(ratio: float) -> str:
    if ratio < 1.25:
        return "the step needs the synchronized plans"
    return "it does not" if ratio >= 1.5 else "unclear"


def close_pairs(plans: pd.DataFrame, column: str, cond) -> float:
    """Pairs of flights per table passing the same resource less than 1 s apart (nominal
    passage: release + the resource's distance along the route / cruise speed)."""
    offsets = load_scenario(cond.scenario).resource_offsets_m()
    close, tables = 0, 0
    for _, t in plans.groupby("table"):
        tables += 1
        release, speed = t[column].to_numpy(), t["cruise_mps"].to_numpy()
        for j in range(offsets.shape[1]):
            off = offsets[t["route"].to_numpy(), j]
            at = (release + off / speed)[np.isfinite(off)]
            gaps = np.abs(at[:, None] - at[None, :])[np.triu_indices(len(at), 1)]
            close += int((gaps < CLOSE_S).sum())
    return close / tables


def compute() -> dict[str, pd.DataFrame]:
    """The four tables, by file name."""
    mix = conditions()
    groups = np.array([group(c) for c in mix])
    flights = pd.read_csv(HERE / "flights.csv.gz")
    flights["group"] = groups[flights["condition"].to_numpy()]
    plans = pd.read_csv(HERE / "plans.csv.gz")
    summary = pd.read_csv(W20K / "ema30k" / "summary.csv").set_index("seed")

    curves, readings, by_group = [], [], []
    worst_check = 0.0
    keeping = 0
    for seed in SEEDS:
        mine = flights[flights["model"].str.contains(f"ema30k-s{seed}/")]
        spaced = mine[mine["set"] == "spaced"].groupby("update").apply(pooled).sort_index()
        standard = standard_curve(seed)
        for u, v in mine[mine["set"] == "standard"].groupby("update").apply(pooled).items():
            worst_check = max(worst_check, abs(v / standard[u] - 1))
        curves.append(
            pd.DataFrame(
                {
                    "seed": seed,
                    "update": spaced.index,
                    "spaced": spaced.to_numpy(),
                    "standard": standard.loc[spaced.index].to_numpy(),
                }
            )
        )
        a, b = rule(standard), rule(spaced)
        keeping += b["keeps"]
        readings.append(
            {
                "reading": "S1",
                "seed": seed,
                "standard": a["ratio"],
                "spaced": b["ratio"],
                "standard_keeps": a["keeps"],
                "spaced_keeps": b["keeps"],
                "spaced_best_at": b["best_at"],
            }
        )
        readings.append(
            {"reading": "jumps", "seed": seed, "standard": jumps(standard), "spaced": jumps(spaced)}
        )
        chosen = int(summary.loc[seed, "chosen_update"]) + 1  # a log row: the file's update - 1
        best = mine[mine["update"] == chosen]
        for (name, grp), rows in best.groupby(["set", "group"]):
            by_group.append(
                {
                    "seed": seed,
                    "update": chosen,
                    "set": name,
                    "group": grp,
                    "nmac_per_fh": pooled(rows),
                    "tables": len(rows),
                }
            )
    readings.append(
        {"reading": "S1 verdict", "seed": -1, "spaced": keeping, "verdict": s1_verdict(keeping)}
    )
    one = curves[1].set_index("update")
    ratio = step(one["spaced"])
    readings.append(
        {
            "reading": "S2",
            "seed": 1,
            "standard": step(one["standard"]),
            "spaced": ratio,
            "verdict": s2_verdict(ratio),
        }
    )
    readings.append(
        {"reading": "standard flights vs curve files", "seed": -1, "spaced": worst_check}
    )

    plan_rows = []
    for k, cond in enumerate(mix):
        p = plans[plans["condition"] == k]
        for column, name in (("release_s", "standard"), ("spaced_release_s", "spaced")):
            plan_rows.append(
                {
                    "condition": k,
                    "name": cond.name,
                    "group": group(cond),
                    "set": name,
                    "ground_delay_s": float((p[column] - p["scheduled_s"]).mean()),
                    "pairs_within_1s_per_table": close_pairs(p, column, cond),
                    "statuses": ";".join(sorted(p["status"].unique())) if name == "spaced" else "",
                    "max_gap": float(p["gap"].max()) if name == "spaced" else 0.0,
                }
            )
    return {
        "curves.csv": pd.concat(curves, ignore_index=True),
        "groups.csv": pd.DataFrame(by_group),
        "plans.csv": pd.DataFrame(plan_rows),
        "readings.csv": pd.DataFrame(readings),
    }


def main() -> None:
    for name, frame in compute().items():
        frame.to_csv(HERE / name, index=False, float_format="%.6g")
    print(pd.read_csv(HERE / "readings.csv").to_string())


if __name__ == "__main__":
    main()

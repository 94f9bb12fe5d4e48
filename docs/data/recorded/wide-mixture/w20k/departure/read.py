"""Read ``../../PREREGISTERED-departure.md``: the jumps of every run's fresh-table curve beside
the changes of its greedy decisions at the lone departures' inputs.

    python read.py    # from this folder: writes pairs.csv, readings.csv
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
W20K = HERE.parent
RUNS = (
    "clip-s0", "clip-s2", "ema-s0", "ema-s1", "ema-s2", "ema-s3", "ema270-s4", "ema95-s2",
    "ent-s0", "kl-s0", "ema30k-s0", "ema30k-s1", "ema30k-s2", "ema30k-s3", "ema30k-s4",
)
SHUFFLES = 10_000
SLOW, HOLD, UP = 0, 1, 2


def curve(run: str) -> pd.Series:
    """NMAC/fh on root 80000's 270 fresh tables by row of log.csv (the file's number)."""
    study, seed = run.rsplit("-s", 1)
    flown = pd.read_csv(W20K / study / f"curve-s{seed}.csv")
    flown = flown[flown["root"].astype(str) == "80000"]
    rows = flown["model"].str.extract(r"update-(\d+)\.pt")[0].astype(int)
    return pd.Series(flown["eval_nmac_per_fh"].to_numpy(), index=rows.to_numpy()).sort_index()


def changed(a: pd.DataFrame, b: pd.DataFrame) -> list[str]:
    """Inputs whose greedy advisory differs from a to b (hold and speed-up at 70 kt alike)."""
    out = []
    for (route, kt), x, y in zip(
        a[["route", "cruise_kt"]].itertuples(index=False), a["greedy"], b["greedy"], strict=True
    ):
        if kt == 70 and {x, y} <= {HOLD, UP}:
            continue
        if x != y:
            out.append(f"{route} {kt}")
    return out


def pairs() -> pd.DataFrame:
    greedy = pd.read_csv(HERE / "greedy.csv.gz")
    rows = []
    for run in RUNS:
        g = greedy[greedy["run"] == run]
        n = curve(run)
        kept = sorted(g["update"].unique())
        half = (kept[-1] + 1) / 2  # 625 updates: 312.5; 938: 469
        by = {u: part.reset_index(drop=True) for u, part in g.groupby("update")}
        for u, v in zip(kept[:-1], kept[1:], strict=True):
            if u < half:
                continue
            flips = changed(by[u], by[v])
            rows.append({
                "run": run, "update": u, "next": v, "nmac_per_fh": n[u], "next_nmac_per_fh": n[v],
                "jump": abs(np.log(n[v] / n[u])), "change": bool(flips), "inputs": "; ".join(flips),
            })
    return pd.DataFrame(rows)


def reading(table: pd.DataFrame, label: str, seed: int = 0) -> dict:
    """Median-J ratio, the one-sided within-run permutation p-value, and the words' verdict."""
    yes, no = table[table["change"]], table[~table["change"]]
    if yes.empty or no.empty:
        return {
            "reading": label, "pairs": len(table), "with_change": len(yes), "verdict": "unclear"
        }
    ratio = yes["jump"].median() / no["jump"].median()
    observed = yes["jump"].mean() - no["jump"].mean()
    rng = np.random.default_rng(seed)
    jump = table["jump"].to_numpy()
    labels = table["change"].to_numpy()
    groups = [np.flatnonzero(table["run"].to_numpy() == r) for r in table["run"].unique()]
    hits = 0
    for _ in range(SHUFFLES):
        shuffled = labels.copy()
        for idx in groups:
            shuffled[idx] = rng.permutation(labels[idx])
        if jump[shuffled].mean() - jump[~shuffled].mean() >= observed:
            hits += 1
    p = (hits + 1) / (SHUFFLES + 1)
    verdict = (
        "supports" if ratio >= 2 and p < 0.01
        else "against" if ratio < 1.25 or p >= 0.1
        else "unclear"
    )
    return {
        "reading": label, "pairs": len(table), "with_change": len(yes),
        "median_jump_change": yes["jump"].median(), "median_jump_none": no["jump"].median(),
        "ratio": ratio, "p": p, "verdict": verdict,
    }


def compute() -> dict[str, pd.DataFrame]:
    table = pairs()
    top = table.nlargest(10, "jump")
    rows = [
        reading(table, "all 15 runs"),
        reading(table[table["run"] != "ema30k-s1"], "without ema30k-s1"),
        {"reading": "of the 10 largest jumps, pairs with a change", "pairs": 10,
         "with_change": int(top["change"].sum())},
    ]
    return {"pairs.csv": table, "readings.csv": pd.DataFrame(rows)}


if __name__ == "__main__":
    for name, frame in compute().items():
        frame.to_csv(HERE / name, index=False, float_format="%.6g")
        print(name, frame.to_string(), sep="\n")

"""Summaries of ``PREREGISTERED-noise.md`` (run in this folder).

    python summary.py spread spread.csv > spread-summary.csv
    python summary.py curves curve-s1.csv [curve-s3.csv ...] > curves-summary.csv
    python summary.py recheck recheck-s3.csv [...] > recheck-summary.csv
    python summary.py figure curves.png curve-s1.csv [...]

``spread``: one row per policy (a 20k seed's ``best.pt`` or ``last.pt``) over the 8 fresh
54-table sets: the mean, standard deviation, smallest and largest NMAC/fh, the largest over the
smallest, and the value the run logged for it on its own selection set.

``curves``: one row per seed: the no-collapse rule (``rl.stability.stability``) applied to the
run's logged 54-table selection curve and to the same updates flown on the 270 fresh tables,
and the correlation of the two curves.

``recheck``: one row per seed whose 270-table curve breaks the rule: its 270-table best and
largest later update, pooled over the 1,080 tables of four more fresh sets (the later over the
best; at most 2 records the 270-table break as the estimate's noise).

``figure``: both curves of every seed, one panel each.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

import pandas as pd

from deconflict.rl.stability import stability

HERE = Path(__file__).resolve().parent
RUNS = HERE.parent  # w20k/: seed-N/log.csv


def seed_of(path: str) -> int:
    return int(re.findall(r"s(\d+)", path)[-1])


def logged(seed: int, runs: Path = RUNS) -> pd.DataFrame:
    log = pd.read_csv(runs / f"seed-{seed}" / "log.csv")
    return log.loc[log["eval_nmac_per_fh"].notna(), ["update", "eval_nmac_per_fh"]]


def spread(path: Path) -> pd.DataFrame:
    table = pd.read_csv(path)
    rows = []
    for model, part in table.groupby("model", sort=False):
        seed = seed_of(str(Path(model).parent.name))
        update = int(part["update"].iloc[0]) - 1  # the log's numbering
        log = logged(seed).set_index("update")["eval_nmac_per_fh"]
        v = part["eval_nmac_per_fh"]
        rows.append(
            {
                "seed": seed,
                "model": Path(model).name,
                "update": update,
                "sets": len(v),
                "selection_logged": float(log.get(update, float("nan"))),
                "fresh_mean": v.mean(),
                "fresh_sd": v.std(ddof=1),
                "fresh_cv": v.std(ddof=1) / v.mean() if v.mean() > 0 else float("nan"),
                "fresh_min": v.min(),
                "fresh_max": v.max(),
                "fresh_max_over_min": v.max() / v.min() if v.min() > 0 else float("inf"),
            }
        )
    return pd.DataFrame(rows)


def curve(path: Path, runs: Path = RUNS) -> tuple[int, pd.DataFrame]:
    """A seed's logged selection curve (``runs/seed-N/log.csv``) beside its flight on fresh
    tables (``path``), update by update."""
    fresh = pd.read_csv(path)
    fresh = pd.DataFrame(
        {"update": fresh["update"].astype(int) - 1, "fresh": fresh["eval_nmac_per_fh"]}
    )
    seed = seed_of(path.name)
    both = logged(seed, runs).merge(fresh, on="update", how="inner").sort_values("update")
    return seed, both


def rule(values: pd.DataFrame, column: str, prefix: str) -> dict[str, object]:
    s = stability(pd.DataFrame({"update": values["update"], "eval_nmac_per_fh": values[column]}))
    keys = ("best_nmac_per_fh", "best_at_update", "max_after_best", "ratio_after_best")
    out: dict[str, object] = {f"{prefix}_{k}": s[k] for k in keys}
    later = values.loc[values["update"] > s["best_at_update"]]
    worst = later["update"].iloc[int(later[column].to_numpy().argmax())] if len(later) else -1
    out[f"{prefix}_max_after_at_update"] = int(worst)
    out[f"{prefix}_above_twice_best"] = s["above_twice_best"]
    out[f"{prefix}_keeps_rule"] = not s["collapsed"]
    return out


def curves(paths: list[Path]) -> pd.DataFrame:
    rows = []
    for path in paths:
        seed, both = curve(path)
        rows.append(
            {
                "seed": seed,
                "evaluations": len(both),
                **rule(both, "eval_nmac_per_fh", "sel54"),
                **rule(both, "fresh", "fresh270"),
                "correlation": both["eval_nmac_per_fh"].corr(both["fresh"]),
            }
        )
    return pd.DataFrame(rows)


def recheck(paths: list[Path]) -> pd.DataFrame:
    rows = []
    for path in paths:
        flown = pd.read_csv(path).sort_values("update")  # the best comes before the later one
        best, later = flown.iloc[0], flown.iloc[1]
        ratio = later["eval_nmac_per_fh"] / best["eval_nmac_per_fh"]
        rows.append(
            {
                "seed": seed_of(path.name),
                "tables": int(best["tables"]),
                "best_update": int(best["update"]) - 1,
                "best_nmac_per_fh": best["eval_nmac_per_fh"],
                "later_update": int(later["update"]) - 1,
                "later_nmac_per_fh": later["eval_nmac_per_fh"],
                "later_over_best": ratio,
                "recorded_as": "noise" if ratio <= 2 else "policy change",
            }
        )
    return pd.DataFrame(rows)


def panels(count: int) -> tuple[Any, list[Any]]:
    """A figure of ``count`` panels, one above the other, sharing the update axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, grid = plt.subplots(count, 1, figsize=(7, 2.2 * count), sharex=True, squeeze=False)
    return fig, list(grid[:, 0])


def save(fig: Any, axes: list[Any], out: Path) -> None:
    """Legend on the top panel, the update axis on the bottom one, ``out`` written."""
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("update")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def figure(out: Path, paths: list[Path]) -> None:
    fig, axes = panels(len(paths))
    for ax, path in zip(axes, paths, strict=True):
        seed, both = curve(path)
        ax.plot(both["update"], both["eval_nmac_per_fh"], label="54 selection tables (logged)")
        ax.plot(both["update"], both["fresh"], label="270 fresh tables")
        ax.set_yscale("log")
        ax.set_ylabel(f"seed {seed}\nNMAC/fh")
    save(fig, axes, out)


def main() -> None:
    what = sys.argv[1]
    if what == "spread":
        spread(Path(sys.argv[2])).to_csv(sys.stdout, index=False)
    elif what == "curves":
        curves([Path(p) for p in sys.argv[2:]]).to_csv(sys.stdout, index=False)
    elif what == "recheck":
        recheck([Path(p) for p in sys.argv[2:]]).to_csv(sys.stdout, index=False)
    elif what == "figure":
        figure(Path(sys.argv[2]), [Path(p) for p in sys.argv[3:]])
    else:
        raise SystemExit(f"unknown summary '{what}': use spread, curves, recheck or figure")


if __name__ == "__main__":
    main()

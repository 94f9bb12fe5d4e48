"""The seed spread of one training command (``deconflict train --seeds``): the same run
trained with several root seeds, each into ``<out>/seed-<k>/``, and the min / median / max
over seeds of every held-out goal metric (``spread.csv``). The seed list itself is read by
the CLI (``deconflict.cli.train``), before anything heavy loads."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

SPREAD_METRICS = (
    ("marl", "mac_est_per_100k_fh"),
    ("marl", "mac_est_upper95_per_100k_fh"),
    ("none", "mac_est_per_100k_fh"),
    ("", "risk_ratio"),
    ("marl", "nmac_per_fh"),
    ("marl", "lowc_per_fh"),
    ("marl", "airborne_delay_s"),
    ("marl", "ground_delay_s"),
    ("marl", "meets_tls"),
)
"""(method, value) of each held-out condition in the spread; ``meets_tls`` is 1 where the
MARL verdict is 'meets' (so its median over seeds says whether most seeds meet the TLS)."""


STABILITY_METRICS = (
    "best_nmac_per_fh",
    "max_after_best",
    "above_twice_best",
    "collapsed",
    "peak_slow_share",
    "queue_updates",
    "peak_train_nmac_per_episode",
)
"""Values of each run's no-collapse summary (:func:`deconflict.rl.stability.stability`) in
the spread (``collapsed`` is 1 where the run breached twice its best; the last three describe
its queue episode, :func:`deconflict.rl.stability.queue_episode`)."""


def condition_name(cond: Mapping[str, Any]) -> str:
    """``C=7 heuristic high`` or ``no DCB high``; a mixture condition's own name."""
    if "name" in cond:
        return str(cond["name"])
    cap = cond["capacity"]
    where = "no DCB" if cap is None else f"C={cap} {cond['dcb_method']}"
    return f"{where} {cond['level']}"


def _value(cond: Mapping[str, Any], method: str, name: str) -> float:
    if name == "meets_tls":
        return float(cond[method]["tls_verdict"] == "meets")
    got = cond[name] if not method else cond[method][name]
    return float("nan") if got is None else float(got)


def spread_table(reports: Mapping[int, Mapping[str, Any]]) -> pd.DataFrame:
    """One row per (held-out condition, metric): each seed's value, then min, median, max.

    Args:
        reports: ``heldout.json`` of each seed's run, by seed.
    """
    rows = []
    seeds = list(reports)
    first = reports[seeds[0]]["conditions"]
    for k, cond in enumerate(first):
        for method, name in SPREAD_METRICS:
            values = [_value(reports[s]["conditions"][k], method, name) for s in seeds]
            finite = np.asarray([v for v in values if not np.isnan(v)])
            row: dict[str, Any] = {
                "condition": condition_name(cond),
                "metric": f"{method} {name}".strip(),
            }
            row.update({f"seed_{s}": v for s, v in zip(seeds, values, strict=True)})
            for stat, fn in (("min", np.min), ("median", np.median), ("max", np.max)):
                row[stat] = float(fn(finite)) if finite.size else float("nan")
            rows.append(row)
    for name in STABILITY_METRICS:
        if all(name in reports[s].get("stability", {}) for s in seeds):
            values = [float(reports[s]["stability"][name]) for s in seeds]
            rows.append(
                {
                    "condition": "selection",
                    "metric": name,
                    **{f"seed_{s}": v for s, v in zip(seeds, values, strict=True)},
                    "min": min(values),
                    "median": float(np.median(values)),
                    "max": max(values),
                }
            )
    chosen = [float(reports[s]["chosen_after_episodes"]) for s in seeds]
    rows.append(
        {
            "condition": "selection",
            "metric": "chosen_after_episodes",
            **{f"seed_{s}": v for s, v in zip(seeds, chosen, strict=True)},
            "min": min(chosen),
            "median": float(np.median(chosen)),
            "max": max(chosen),
        }
    )
    return pd.DataFrame(rows)

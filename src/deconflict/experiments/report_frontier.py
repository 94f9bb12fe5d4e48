"""The report's strategic-frontier section, from ``frontier.csv`` and ``frontier_best.csv``.

The paper's reference is its only configuration under the TLS, MARL+DCB C=7, and its ground
delay at each level (:mod:`deconflict.experiments.paper`).
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from deconflict.experiments.paper import paper_value
from deconflict.experiments.report_format import fixed, fmt, sig

PAPER_BEST = "MARL+DCB C=7"
"""The paper's least-delay configuration meeting the TLS (its comparison table)."""
TACTICAL_NAMES = {"none": "no tactical", "rule": "rule-based", "marl": "MARL"}
"""How the report names the tactical methods."""


def frontier(res: dict[str, Any]) -> dict[str, Any] | None:
    """Rows of the best-configuration table per basis, the zero-NMAC conflict-free points and
    the grid's size; None when the folder has no frontier."""
    points, best = res.get("frontier"), res.get("frontier_best")
    if points is None or best is None:
        return None
    rows: dict[str, list[list[str]]] = {}
    for basis, group in best.groupby("basis", sort=False):
        rows[str(basis)] = [_best_row(r) for _, r in group.iterrows()]
    free = points[(points["family"] == "conflict-free") & (points["tactical"] == "none")]
    levels = list(dict.fromkeys(points["level"]))
    return {
        "levels": levels,
        "points": len(points),
        "planners": len(set(points["planner"])),
        "runs": int(points["runs"].min()),
        "best": rows,
        "free_rows": [
            [
                str(r["planner"]),
                str(r["level"]),
                str(r["uncertainty"]),
                fixed(r["ground_delay_s"], 1),
                f"{r['tls_nmac_count_default']:.0f}",
                sig(r["mac_est_upper95_per_100k_fh_default"], 3),
            ]
            for _, r in free.iterrows()
        ],
        "paper_best": PAPER_BEST,
        "paper_rows": [
            [lvl, fixed(paper_value(PAPER_BEST, "ground_delay_s", lvl), 1)] for lvl in levels
        ],
    }


def _best_row(r: pd.Series) -> list[str]:
    meets = r["status"] == "meets"
    return [
        str(r["level"]),
        str(r["uncertainty"]),
        TACTICAL_NAMES.get(str(r["tactical"]), str(r["tactical"])),
        str(r["planner"]) if meets else f"none meets (nearest: {r['planner']})",
        fmt(r["ground_delay_s"], r["ground_delay_s_ci95"], 1),
        sig(r["mac_est_per_100k_fh"], 3),
        sig(r["mac_est_upper95_per_100k_fh"], 3),
        str(r["tls_verdict"])
        + (
            "" if meets or pd.isna(r["tls_runs_needed"]) else f" (~{r['tls_runs_needed']:.0f} runs)"
        ),
    ]

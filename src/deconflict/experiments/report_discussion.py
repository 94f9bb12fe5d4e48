"""The numbers of the report's §8 ("Where and why our numbers differ"), from the saved results.

``templates/discussion.md.j2`` writes the sentences; which of them it writes is chosen by
these numbers (a check that fails says so).
"""

from __future__ import annotations

import math
from typing import Any

import pandas as pd

from deconflict.demand.uncertainty import Uncertainty
from deconflict.experiments.config import RunConfig
from deconflict.experiments.paper import (
    LEVELS,
    PAPER_TRAINING_EPISODES,
    PAPER_TRAINING_HARDWARE,
    TLS_MAC_PER_100K_FH,
    paper_risk_ratio,
    paper_sweep,
)
from deconflict.experiments.report_sections import cell, mixture_tables, paper

DCB_ROWS = ("DCB C=1", "rule+DCB C=4", "MARL+DCB C=7")
"""The comparison's rows with MILP DCB at C = 1, 4, 7."""


def ratios(comp: pd.DataFrame, method: str, metric: str) -> list[float]:
    """Ours ÷ the paper's of ``metric`` at every level (NaN where either is missing or 0)."""
    out = []
    for level in LEVELS:
        ref = paper(method, metric, level)
        out.append(cell(comp, method, level, metric)[0] / ref if ref else math.nan)
    return out


def _capacities(value: Any) -> str:
    """The training capacity (or capacities, for a curriculum) as ``7`` or ``4, none``."""
    if isinstance(value, list):
        return ", ".join("none" if c is None else str(c) for c in value)
    return str(value)


def _eta_study(sens: pd.DataFrame) -> dict[str, float] | None:
    """Estimated MACs of DCB C = 4 without a tactical method, with geometric and fixed ETAs."""
    rows = {
        eta: sens[(sens["method"] == "DCB C=4") & (sens["eta_mode"] == eta)]
        for eta in ("geometry", "paper")
    }
    if any(r.empty for r in rows.values()):
        return None
    return {eta: float(r["mac_est_per_100k_fh"].iloc[0]) for eta, r in rows.items()}


def _rare(res: dict[str, Any]) -> dict[str, int] | None:
    """NMAC encounters behind MARL+DCB C=7's estimate (high demand), and the runs with any."""
    ep = res.get("episodes")
    if ep is None or ep.empty:
        return None
    spec = res["meta"]["spec"]
    key = RunConfig(
        level="high",
        strategic="milp",
        capacity=7,
        tactical="marl",
        detection=spec["detection"],
        model=spec["model"],
        uncertainty=Uncertainty(**(spec.get("uncertainty") or {})),
    ).key
    rows = ep[ep["config"] == key]
    if rows.empty:
        return None
    return {
        "n": int(rows["nmac_encounters"].sum()),
        "hit": int((rows["nmac_encounters"] > 0).sum()),
        "runs": len(rows),
    }


def _marl(res: dict[str, Any]) -> dict[str, Any]:
    """The default policy: its training (from ``reproduce.json``) and its numbers."""
    comp = res["comparison"]
    train = res["meta"].get("model_training") or {}
    m7, _ = cell(comp, "MARL+DCB C=7", "high", "mac_est_per_100k_fh")
    verdict = (
        "no result: its runs failed"
        if math.isnan(m7)
        else "under the TLS"
        if m7 <= TLS_MAC_PER_100K_FH
        else "above the TLS"
    )
    update = train.get("update")
    return {
        "capacity": train.get("capacity"),
        "capacities": _capacities(train.get("capacity")),
        "mixture": (
            mixture_tables(train["mixture"], train.get("dcb_method") or "?")
            if train.get("mixture")
            else None
        ),
        "dcb_method": train.get("dcb_method") or "?",
        "episodes": train.get("episodes"),
        "kept_after": None if update is None else update * (train.get("episodes_per_update") or 32),
        "delay_penalty": float(train.get("delay_penalty") or 0.0),
        "paper_episodes": PAPER_TRAINING_EPISODES,
        "paper_hardware": PAPER_TRAINING_HARDWARE,
        "mac_ratios": ratios(comp, "MARL", "mac_est_per_100k_fh"),
        "mac_c7": m7,
        "paper_mac_c7": paper("MARL+DCB C=7", "mac_est_per_100k_fh", "high"),
        "verdict": verdict,
        "rare": _rare(res),
        "delay_none": cell(comp, "MARL", "high", "airborne_delay_s")[0],
        "delay_c7": cell(comp, "MARL+DCB C=7", "high", "airborne_delay_s")[0],
        "paper_delay_none": paper("MARL", "airborne_delay_s", "high"),
        "paper_delay_c7": paper("MARL+DCB C=7", "airborne_delay_s", "high"),
        "risk_ratio": cell(comp, "MARL", "high", "mac_est_per_100k_fh")[0]
        / cell(comp, "no intervention", "high", "mac_est_per_100k_fh")[0],
    }


def discussion(res: dict[str, Any]) -> dict[str, Any]:
    """Everything §8 writes: ratios to the paper, the ETA study, the MARL policy's numbers."""
    comp, p = res["comparison"], res["pmac"]
    none = "no intervention"
    return {
        "none": {
            "ground_delay": ratios(comp, none, "ground_delay_s"),
            "lowc": ratios(comp, none, "lowc_per_fh"),
            "mac": ratios(comp, none, "mac_est_per_100k_fh"),
        },
        "pmac": {
            "one_s": p["bases"]["sample_1s"]["p_mac_given_nmac"],
            "ratio_to_paper": p["ratio_to_paper"],
            "encounter": p["p_mac_given_nmac"],
        },
        # NaN where a row failed
        "dcb_ground_delay": [
            cell(comp, m, "high", "ground_delay_s")[0] / paper(m, "ground_delay_s", "high")
            for m in DCB_ROWS
        ],
        "eta_c4": _eta_study(res["sensitivity"]),
        "paper_none_c4": paper_sweep("none", 4),
        "rule": {
            "risk_ratio": cell(comp, "rule", "high", "risk_ratio")[0],
            "paper_risk_ratio": paper_risk_ratio("rule", "high"),
            "alerts": ratios(comp, "rule", "alerts_per_flight"),
        },
        "marl": _marl(res),
    }

"""The numbers of the report's sections on the two bases of the safety numbers, the TLS
verdicts and the goals of the paper-basis reproduction (issue 7), from the saved tables only.

``templates/bases.md.j2`` writes them (and §1, P(MAC|NMAC) on every basis).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

from deconflict.experiments.paper import (
    LEVELS,
    PAPER_COMPARISON,
    PAPER_P_MAC_GIVEN_NMAC,
    paper_sweep,
    paper_value,
)
from deconflict.experiments.report_format import MISSING, cap, fixed, sig
from deconflict.metrics.basis import BASES

GOAL_TOLERANCES = {
    "lowc": 0.15,
    "mac_none": 0.15,
    "mac_dcb_factor": 1.5,
    "alerts": 0.20,
    "p_1s": 0.50,
}
"""Tolerances of the paper-basis goals (issue 7)."""

PAPER_DCB_ROWS = {1: "DCB C=1", 4: "rule+DCB C=4", 7: "MARL+DCB C=7"}
"""The paper's comparison rows with DCB, by capacity."""


def load_basis_results(folder: Path) -> dict[str, Any]:
    """The paper-basis tables and the paper-settings P(MAC|NMAC) of a reproduction folder
    (None where a file is absent)."""
    sub = folder / "paper_basis"
    out: dict[str, Any] = {}
    for name in ("comparison_summary", "capacity_sweep", "tls"):
        path = sub / f"{name}.csv"
        out[f"paper_{name}"] = pd.read_csv(path) if path.is_file() else None
    for name, path in (
        ("marl_spread", folder / "marl_spread.csv"),
        ("paper_marl_spread", sub / "marl_spread.csv"),
        ("marl_policies", folder / "marl_policies.csv"),
        ("paper_marl_policies", sub / "marl_policies.csv"),
        ("dcb_paper_eta", folder / "dcb_paper_eta.csv"),
    ):
        out[name] = pd.read_csv(path) if path.is_file() else None
    path = folder / "pmac_paper.json"
    out["pmac_paper"] = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None
    return out


def _row(summary: pd.DataFrame | None, method: str, level: str) -> pd.Series | None:
    if summary is None:
        return None
    r = summary[(summary["method"] == method) & (summary["level"] == level)]
    return None if r.empty else r.iloc[0]


def _with_verdict(table: pd.DataFrame | None, **match: Any) -> str:
    """``12.34 fails``: estimated MACs and TLS verdict of the row matching ``match``."""
    if table is None:
        return MISSING
    pick = table
    for column, value in match.items():
        pick = pick[pick[column].isna() if value is None else pick[column] == value]
    if pick.empty:
        return MISSING
    return f"{fixed(pick.iloc[0]['mac_est_per_100k_fh'])} {pick.iloc[0]['tls_verdict']}"


def pmac_rows(res: dict[str, Any]) -> list[list[str]]:
    """§1: P(MAC|NMAC) on every basis, with both on-MAC settings."""
    rows = []
    for label, est in (
        ("collisions end both (default)", res["pmac"]),
        ("follower deleted (paper basis)", res.get("pmac_paper")),
    ):
        if not est or "bases" not in est:
            continue
        for name, b in est["bases"].items():
            p = b["p_mac_given_nmac"]
            rows.append(
                [
                    label,
                    name,
                    f"{b['mac']:.0f} / {b['nmac']:.0f}",
                    sig(p),
                    MISSING if p is None else f"{sig(b['ci95_low'])} – {sig(b['ci95_high'])}",
                    sig(PAPER_P_MAC_GIVEN_NMAC) if name == "sample_1s" else "",
                ]
            )
    return rows


def comparison_rows(res: dict[str, Any]) -> list[list[str]]:
    """The comparison on both bases, beside the paper's LoWC, estimated MACs and alerts."""
    comp, other = res["comparison"], res.get("paper_comparison_summary")
    rows = []
    for method in PAPER_COMPARISON:
        for level in LEVELS:
            d, p = _row(comp, method, level), _row(other, method, level)
            if d is None:
                continue

            def ours(metric: str, digits: int = 2, p: pd.Series | None = p) -> str:
                return MISSING if p is None else fixed(p[metric], digits)

            def ref(metric: str, digits: int = 2, m: str = method, lvl: str = level) -> str:
                return fixed(paper_value(m, metric, lvl), digits)

            rows.append(
                [
                    method,
                    level,
                    f"{fixed(d['mac_est_per_100k_fh'])} ≤ "
                    f"{fixed(d['mac_est_upper95_per_100k_fh'])}",
                    str(d["tls_verdict"]),
                    ours("lowc_per_fh", 1),
                    ref("lowc_per_fh", 1),
                    ours("mac_est_per_100k_fh"),
                    ref("mac_est_per_100k_fh"),
                    MISSING if p is None else str(p["tls_verdict"]),
                    ours("alerts_per_flight", 1),
                    ref("alerts_per_flight", 1),
                ]
            )
    return rows


def sweep_bases(res: dict[str, Any]) -> dict[str, Any]:
    """The capacity sweep with verdicts on both bases, and the largest C meeting the TLS."""
    sweep, other = res["sweep"], res.get("paper_capacity_sweep")
    methods = list(dict.fromkeys(sweep["tactical"]))
    header = ["C"]
    for m in methods:
        header += [f"{m}: default"] + ([f"{m}: paper basis"] if other is not None else [])
        header += ["paper"]
    rows = []
    for c in dict.fromkeys(sorted(sweep["capacity"])):
        row = [str(c)]
        for m in methods:
            row.append(_with_verdict(sweep, capacity=c, tactical=m))
            if other is not None:
                row.append(_with_verdict(other, capacity=c, tactical=m))
            row.append(fixed(paper_sweep(m, int(c))))
        rows.append(row)
    tls_rows = []
    for label, tls in (("default", res["tls"]), ("paper", res.get("paper_tls"))):
        if tls is None:
            continue
        for _, r in tls.iterrows():
            undecided = r.get("undecided_capacities")
            tls_rows.append(
                [
                    label,
                    str(r["tactical"]),
                    cap(r["largest_capacity_meeting_tls"]),
                    "" if pd.isna(undecided) else str(undecided or ""),
                    cap(r["paper_largest_capacity"]),
                ]
            )
    return {"header": header, "rows": rows, "tls_rows": tls_rows}


def marl_spread(res: dict[str, Any]) -> dict[str, Any] | None:
    """The comparison's MARL rows as the spread over every shipped policy, on both bases, and
    each policy's estimated MACs at high demand (None without the spread tables)."""
    rows = []
    models: list[str] = []
    for label, spread in (
        ("default", res.get("marl_spread")),
        ("paper", res.get("paper_marl_spread")),
    ):
        for _, r in spread.iterrows() if spread is not None else ():
            models = str(r["models"]).split()

            def span(metric: str, digits: int = 2, r: pd.Series = r) -> str:
                return (
                    f"{fixed(r[f'{metric}_min'], digits)} – {fixed(r[f'{metric}_max'], digits)} "
                    f"({fixed(r[f'{metric}_median'], digits)})"
                )

            method, level = str(r["method"]), str(r["level"])
            rows.append(
                [
                    method,
                    level,
                    label,
                    span("mac_est_per_100k_fh"),
                    fixed(paper_value(method, "mac_est_per_100k_fh", level)),
                    f"{r['tls_meets']} / {r['tls_fails']} / {r['tls_undecided']}",
                    span("lowc_per_fh", 1),
                    span("airborne_delay_s", 1),
                    fixed(paper_value(method, "airborne_delay_s", level), 1),
                ]
            )
    if not rows:
        return None
    return {"models": models, "rows": rows, "per_policy": per_policy_rows(res)}


def per_policy_rows(res: dict[str, Any]) -> list[list[str]] | None:
    """Estimated MACs and verdict of each shipped policy at high demand, on both bases (the
    default policy's rows have no model name)."""
    default, other = res.get("marl_policies"), res.get("paper_marl_policies")
    if default is None or other is None:
        return None
    rows = []
    for k, policy in enumerate(res["shipped_policies"]):
        model = None if k == 0 else policy["name"]
        row = [f"`{policy['name']}`"]
        for method in ("MARL", "MARL+DCB C=7"):
            for table in (default, other):
                row.append(_with_verdict(table, model=model, method=method, level="high"))
        rows.append(row)
    return rows


def _ratio_text(values: list[float]) -> str:
    return " / ".join(f"{r:.2f}×" for r in values)


def goals(res: dict[str, Any]) -> list[list[str]]:
    """Each paper-basis goal of issue 7: what, measured, target, met / not met."""
    other, sweep = res.get("paper_comparison_summary"), res.get("paper_capacity_sweep")
    out: list[list[str]] = []
    if other is None:
        return out

    def ratio(method: str, metric: str, level: str) -> float:
        r, ref = _row(other, method, level), paper_value(method, metric, level)
        return math.nan if r is None or not ref else float(r[metric]) / ref

    def within(key: str, label: str, rs: list[float], skip_missing: bool = True) -> list[str]:
        tol = GOAL_TOLERANCES[key]
        met = all(abs(r - 1) <= tol for r in rs if not (skip_missing and math.isnan(r)))
        return [label, _ratio_text(rs), f"within ±{tol:.0%}", "met" if met else "not met"]

    for metric, key, label in (
        ("lowc_per_fh", "lowc", "No intervention: LoWC/fh"),
        ("mac_est_per_100k_fh", "mac_none", "No intervention: est. MAC"),
    ):
        out.append(within(key, label, [ratio("no intervention", metric, lvl) for lvl in LEVELS]))
    if sweep is not None:
        none = sweep[(sweep["tactical"] == "none") & sweep["capacity"].between(2, 7)]
        rs = []
        for _, r in none.iterrows():
            ref = paper_sweep("none", int(r["capacity"]))
            rs.append(float(r["mac_est_per_100k_fh"]) / ref if ref else math.nan)
        f = GOAL_TOLERANCES["mac_dcb_factor"]
        met = bool(rs) and all(1 / f <= r <= f for r in rs)
        out.append(
            [
                "No intervention + MILP DCB C = 2..7 (high): est. MAC",
                _ratio_text(rs),
                f"within a factor {f}",
                "met" if met else "not met",
            ]
        )
    # a level without alerts misses this goal (rule-based issues commands at every level)
    rs = [ratio("rule", "alerts_per_flight", lvl) for lvl in LEVELS]
    out.append(within("alerts", "Rule-based alerts (commands issued)", rs, skip_missing=False))
    est = res.get("pmac_paper")
    if est and "bases" in est and est["bases"]["sample_1s"]["p_mac_given_nmac"]:
        p = est["bases"]["sample_1s"]["p_mac_given_nmac"]
        r = p / PAPER_P_MAC_GIVEN_NMAC
        tol = GOAL_TOLERANCES["p_1s"]
        out.append(
            [
                "P(MAC|NMAC) on the 1 s basis",
                f"{sig(p)} ({r:.2f}×)",
                f"within ±{tol:.0%} of {sig(PAPER_P_MAC_GIVEN_NMAC)}",
                "met" if abs(r - 1) <= tol else "not met",
            ]
        )
    return out


def dcb_paper_eta_rows(res: dict[str, Any]) -> list[list[str]] | None:
    """MILP ground delays with the authors' ETAs per capacity (high / medium / low), beside
    the paper's comparison row at the same capacity (None without the table)."""
    table = res.get("dcb_paper_eta")
    if table is None:
        return None
    rows = []
    for c, group in table.groupby("capacity"):
        cells = []
        for level in LEVELS:
            r = group[group["level"] == level]
            cells.append(MISSING if r.empty else fixed(r.iloc[0]["ground_delay_s"], 1))
        label = PAPER_DCB_ROWS.get(int(c))
        ref = (
            " / ".join(fixed(paper_value(label, "ground_delay_s", lvl), 1) for lvl in LEVELS)
            if label
            else MISSING
        )
        rows.append([str(int(c)), " / ".join(cells), ref])
    return rows


def bases(res: dict[str, Any]) -> dict[str, Any]:
    """Everything the sections on the two bases write."""
    return {
        "pmac_runs": res["pmac"].get("runs", math.nan),
        "pmac_rows": pmac_rows(res),
        "descriptions": [(b.name, b.description) for b in BASES.values()],
        "comparison_rows": comparison_rows(res),
        "sweep": sweep_bases(res),
        "spread": marl_spread(res),
        "goals": goals(res),
        "dcb_paper_eta": dcb_paper_eta_rows(res),
    }

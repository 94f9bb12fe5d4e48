"""Report sections on the two bases of the safety numbers, the TLS verdicts and the goals of
the paper-basis reproduction (issue 7), rendered from the saved tables only."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

from deconflict.experiments.paper import LEVELS, PAPER_COMPARISON, paper_sweep
from deconflict.metrics.basis import BASES, PAPER_P_MAC_GIVEN_NMAC

GOAL_TOLERANCES = {
    "lowc": 0.15,
    "mac_none": 0.15,
    "mac_dcb_factor": 1.5,
    "alerts": 0.20,
    "p_1s": 0.50,
}
"""Tolerances of the paper-basis goals (issue 7)."""


def load_basis_results(folder: Path) -> dict[str, Any]:
    """The paper-basis tables and the paper-settings P(MAC|NMAC) of a reproduction folder
    (empty where a file is absent)."""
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
    ):
        out[name] = pd.read_csv(path) if path.is_file() else None
    path = folder / "pmac_paper.json"
    out["pmac_paper"] = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None
    path = folder / "dcb_paper_eta.csv"
    out["dcb_paper_eta"] = pd.read_csv(path) if path.is_file() else None
    return out


def _f(x: Any, digits: int = 2) -> str:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "–"
    return "–" if math.isnan(v) else f"{v:.{digits}f}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _row(summary: pd.DataFrame | None, method: str, level: str) -> pd.Series | None:
    if summary is None:
        return None
    r = summary[(summary["method"] == method) & (summary["level"] == level)]
    return None if r.empty else r.iloc[0]


def section_pmac_bases(res: dict[str, Any]) -> str:
    """P(MAC|NMAC) on every basis, with both on-MAC settings."""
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
                    "–" if p is None else f"{p:.4g}",
                    "–" if p is None else f"{b['ci95_low']:.4g} – {b['ci95_high']:.4g}",
                    f"{PAPER_P_MAC_GIVEN_NMAC:.4g}" if name == "sample_1s" else "",
                ]
            )
    runs = res["pmac"].get("runs", float("nan"))
    return (
        "## 1. P(MAC | NMAC) on every basis\n\n"
        f"{runs:.0f} unmitigated runs (high demand, Δ only). Every estimator divides the MACs "
        "that happened by an NMAC count; the basis names that count, and the estimated MACs of a "
        "basis multiply its P by NMACs counted the same way. The default basis uses the "
        "per-encounter value; the paper's 5.038e-3 was measured on 1 s samples.\n\n"
        + _table(
            [
                "at a MAC",
                "NMAC count",
                "MACs / NMAC count",
                "P(MAC|NMAC)",
                "95 % CI (bootstrap over runs)",
                "paper",
            ],
            rows,
        )
    )


def section_bases(res: dict[str, Any]) -> str:
    """The two bases side by side: comparison, sweep with verdicts, goals, DCB delays."""
    parts = [
        "## Safety numbers on two bases, TLS verdicts and the paper-basis goals\n\n"
        + "\n".join(f"- **{b.name}**: {b.description}." for b in BASES.values())
        + "\n\nA verdict *meets* the TLS when the one-sided 95 % upper bound of the "
        "estimated MACs is below 0.94 per 100,000 fh, *fails* when the lower bound is "
        "above it, and is *undecided* otherwise (with the runs that would decide it at the "
        "observed rate). Bounds: the more cautious of an exact Poisson bound on the pooled "
        "NMAC count and a Student-t bound over runs."
    ]
    parts.append(_comparison_bases(res))
    parts.append(_sweep_bases(res))
    parts.append(_marl_spread(res))
    parts.append(_goals(res))
    parts.append(_dcb_paper_eta(res))
    return "\n\n".join(p for p in parts if p)


def _comparison_bases(res: dict[str, Any]) -> str:
    comp, paper = res["comparison"], res.get("paper_comparison_summary")
    rows = []
    for method in PAPER_COMPARISON:
        for level in LEVELS:
            d, p = _row(comp, method, level), _row(paper, method, level)
            ref = PAPER_COMPARISON[method]
            i = LEVELS.index(level)
            if d is None:
                continue
            rows.append(
                [
                    method,
                    level,
                    f"{_f(d['mac_est_per_100k_fh'])} ≤ {_f(d['mac_est_upper95_per_100k_fh'])}",
                    str(d["tls_verdict"]),
                    "–" if p is None else _f(p["lowc_per_fh"], 1),
                    _f(ref["lowc_per_fh"][i], 1),
                    "–" if p is None else _f(p["mac_est_per_100k_fh"]),
                    _f(ref["mac_est_per_100k_fh"][i]),
                    "–" if p is None else str(p["tls_verdict"]),
                    "–" if p is None else _f(p["alerts_per_flight"], 1),
                    _f(ref["alerts_per_flight"][i], 1),
                ]
            )
    return (
        "### Method comparison on both bases\n\n"
        "Default basis: estimated MACs (mean ≤ upper 95 % bound) and verdict. Paper basis: "
        "LoWC per fh, estimated MACs and alerts (speed commands issued) beside the paper's.\n\n"
        + _table(
            [
                "method",
                "demand",
                "default: est. MAC",
                "default verdict",
                "paper basis: LoWC",
                "paper",
                "paper basis: est. MAC",
                "paper",
                "paper-basis verdict",
                "paper basis: alerts",
                "paper",
            ],
            rows,
        )
    )


def _marl_spread(res: dict[str, Any]) -> str:
    """The comparison's MARL rows as the spread over every shipped policy, on both bases."""
    rows = []
    models = ""
    for label, spread in (
        ("default", res.get("marl_spread")),
        ("paper", res.get("paper_marl_spread")),
    ):
        if spread is None:
            continue
        for _, r in spread.iterrows():
            ref = PAPER_COMPARISON.get(str(r["method"]), {})
            i = LEVELS.index(r["level"]) if r["level"] in LEVELS else None
            models = str(r["models"])

            def span(metric: str, digits: int = 2, r: pd.Series = r) -> str:
                return (
                    f"{_f(r[f'{metric}_min'], digits)} – {_f(r[f'{metric}_max'], digits)} "
                    f"({_f(r[f'{metric}_median'], digits)})"
                )

            rows.append(
                [
                    str(r["method"]),
                    str(r["level"]),
                    label,
                    span("mac_est_per_100k_fh"),
                    _f(ref["mac_est_per_100k_fh"][i]) if ref and i is not None else "–",
                    f"{r['tls_meets']} / {r['tls_fails']} / {r['tls_undecided']}",
                    span("lowc_per_fh", 1),
                    span("airborne_delay_s", 1),
                    _f(ref["airborne_delay_s"][i], 1) if ref and i is not None else "–",
                ]
            )
    if not rows:
        return ""
    n = len(models.split())
    names = ", ".join(f"`{m}`" for m in models.split())
    return (
        "### MARL rows over every shipped policy\n\n"
        f"The comparison's MARL rows with each of the {n} shipped policies ({names}): "
        "the three seeds of the paper's training (capacity 10, paper's reward: `marl-c10`, "
        "`-s1`, `-s2`) and the two C = 7 policies. Each cell is min – max (median) over the "
        "policies; verdicts count the policies that meet / fail / leave the TLS undecided. "
        "Per-policy rows: `marl_policies.csv` of each basis.\n\n"
        + _table(
            [
                "method",
                "demand",
                "basis",
                "est. MAC /1e5 fh",
                "paper",
                "verdicts m/f/u",
                "LoWC /fh",
                "airborne delay (s)",
                "paper",
            ],
            rows,
        )
        + _marl_per_policy(res)
    )


def _marl_per_policy(res: dict[str, Any]) -> str:
    """Estimated MACs and verdict of each policy at high demand, on both bases."""
    from deconflict.rl.inference import SHIPPED_MODELS

    default, paper = res.get("marl_policies"), res.get("paper_marl_policies")
    if default is None or paper is None:
        return ""
    tables: list[tuple[str, pd.DataFrame]] = [("default", default), ("paper", paper)]
    rows = []
    for k, name in enumerate(SHIPPED_MODELS):
        row = [f"`{name}`"]
        for method in ("MARL", "MARL+DCB C=7"):
            for _, table in tables:
                model = table["model"]
                pick = table[
                    (model.isna() if k == 0 else model == name)
                    & (table["method"] == method)
                    & (table["level"] == "high")
                ]
                row.append(
                    "–"
                    if pick.empty
                    else f"{_f(pick.iloc[0]['mac_est_per_100k_fh'])} {pick.iloc[0]['tls_verdict']}"
                )
        rows.append(row)
    return (
        "\n\nPer policy at high demand (estimated MACs per 100,000 fh and verdict; paper: 195.51 "
        "without DCB, 0.66 at C = 7):\n\n"
        + _table(
            [
                "policy",
                "MARL, default",
                "MARL, paper basis",
                "MARL+DCB C=7, default",
                "MARL+DCB C=7, paper basis",
            ],
            rows,
        )
    )


def _sweep_bases(res: dict[str, Any]) -> str:
    sweep, paper = res["sweep"], res.get("paper_capacity_sweep")
    methods = list(dict.fromkeys(sweep["tactical"]))
    rows = []
    for cap, group in sweep.groupby("capacity"):
        row = [str(cap)]
        for m in methods:
            r = group[group["tactical"] == m]
            row.append(
                "–"
                if r.empty
                else f"{_f(r.iloc[0]['mac_est_per_100k_fh'])} {r.iloc[0]['tls_verdict']}"
            )
            if paper is not None:
                q = paper[(paper["capacity"] == cap) & (paper["tactical"] == m)]
                row.append(
                    "–"
                    if q.empty
                    else f"{_f(q.iloc[0]['mac_est_per_100k_fh'])} {q.iloc[0]['tls_verdict']}"
                )
            row.append(_f(paper_sweep(m, int(cap))))
        rows.append(row)
    header = ["C"]
    for m in methods:
        header += [f"{m}: default"] + ([f"{m}: paper basis"] if paper is not None else [])
        header += ["paper"]
    tls_rows = []
    for label, tls in (("default", res["tls"]), ("paper", res.get("paper_tls"))):
        if tls is None:
            continue
        for _, r in tls.iterrows():
            tls_rows.append(
                [
                    label,
                    str(r["tactical"]),
                    "none"
                    if pd.isna(r["largest_capacity_meeting_tls"])
                    else str(int(r["largest_capacity_meeting_tls"])),
                    str(r.get("undecided_capacities") or "")
                    if not pd.isna(r.get("undecided_capacities"))
                    else "",
                    "none"
                    if pd.isna(r["paper_largest_capacity"])
                    else str(int(r["paper_largest_capacity"])),
                ]
            )
    return (
        "### Capacity sweep on both bases (high demand, MILP DCB)\n\n"
        "Estimated MACs per 100,000 fh and TLS verdict per capacity:\n\n"
        + _table(header, rows)
        + "\n\nLargest capacity whose verdict is *meets* (upper 95 % bound below the TLS):\n\n"
        + _table(["basis", "tactical", "largest C that meets", "undecided at C", "paper"], tls_rows)
    )


def goals(res: dict[str, Any]) -> list[list[str]]:
    """Each paper-basis goal of issue 7: what, measured, target, met / not met."""
    paper, sweep = res.get("paper_comparison_summary"), res.get("paper_capacity_sweep")
    out: list[list[str]] = []
    if paper is None:
        return out

    def ratio(method: str, metric: str, level: str) -> float:
        r = _row(paper, method, level)
        ref = PAPER_COMPARISON[method][metric][LEVELS.index(level)]
        return math.nan if r is None or not ref else float(r[metric]) / float(ref)

    for metric, key, label in (
        ("lowc_per_fh", "lowc", "No intervention: LoWC/fh"),
        ("mac_est_per_100k_fh", "mac_none", "No intervention: est. MAC"),
    ):
        rs = [ratio("no intervention", metric, lvl) for lvl in LEVELS]
        tol = GOAL_TOLERANCES[key]
        met = all(abs(r - 1) <= tol for r in rs if not math.isnan(r))
        out.append(
            [
                label,
                " / ".join(f"{r:.2f}×" for r in rs),
                f"within ±{tol:.0%}",
                "met" if met else "not met",
            ]
        )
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
                " / ".join(f"{r:.2f}×" for r in rs),
                f"within a factor {f}",
                "met" if met else "not met",
            ]
        )
    rs = [ratio("rule", "alerts_per_flight", lvl) for lvl in LEVELS]
    tol = GOAL_TOLERANCES["alerts"]
    out.append(
        [
            "Rule-based alerts (commands issued)",
            " / ".join(f"{r:.2f}×" for r in rs),
            f"within ±{tol:.0%}",
            "met" if all(abs(r - 1) <= tol for r in rs) else "not met",
        ]
    )
    est = res.get("pmac_paper")
    if est and "bases" in est and est["bases"]["sample_1s"]["p_mac_given_nmac"]:
        p = est["bases"]["sample_1s"]["p_mac_given_nmac"]
        r = p / PAPER_P_MAC_GIVEN_NMAC
        tol = GOAL_TOLERANCES["p_1s"]
        out.append(
            [
                "P(MAC|NMAC) on the 1 s basis",
                f"{p:.4g} ({r:.2f}×)",
                f"within ±{tol:.0%} of {PAPER_P_MAC_GIVEN_NMAC:.4g}",
                "met" if abs(r - 1) <= tol else "not met",
            ]
        )
    return out


def _goals(res: dict[str, Any]) -> str:
    rows = goals(res)
    if not rows:
        return ""
    return (
        "### Goals of the paper-basis reproduction (30 runs, high / medium / low)\n\n"
        + _table(["goal", "ours ÷ paper", "target", "status"], rows)
        + "\n\nWhere a goal is missed, the measured causes we can name: our MACs are found "
        "exactly between samples, while the authors' code checks d < 10 m once a second, so "
        "our MAC count (the numerator of every P) is higher; the authors count a pair only "
        "while its leader is within 1000 m and ahead of it on the way to N_2, and issue "
        "decisions every 1 s (their public `rule_based_tactical.py`), while our rule decides "
        "every 5 s, which gives fewer speed commands."
    )


def _dcb_paper_eta(res: dict[str, Any]) -> str:
    table = res.get("dcb_paper_eta")
    if table is None:
        return ""
    rows = []
    for cap, group in table.groupby("capacity"):
        cells = []
        for level in LEVELS:
            r = group[group["level"] == level]
            cells.append("–" if r.empty else _f(r.iloc[0]["ground_delay_s"], 1))
        paper_label = {1: "DCB C=1", 4: "rule+DCB C=4", 7: "MARL+DCB C=7"}.get(int(cap))
        ref = (
            " / ".join(_f(v, 1) for v in PAPER_COMPARISON[paper_label]["ground_delay_s"])
            if paper_label
            else "–"
        )
        rows.append([str(int(cap)), " / ".join(cells), ref])
    return (
        "### DCB ground delay with the authors' ETAs on both resources\n\n"
        "MILP DCB with the fixed 225 / 300 / 150 s ETAs at N_1 and N_2 (high / medium / low, "
        "s per flight):\n\n" + _table(["C", "ours", "paper at the same C"], rows)
    )

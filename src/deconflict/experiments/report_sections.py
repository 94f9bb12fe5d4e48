"""The numbers of the report's main sections (setup, findings, §2–§6), from the saved results.

Each function takes the results of :func:`deconflict.experiments.report.load_results` and
returns what ``templates/report.md.j2`` writes: values, and table rows of formatted cells.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pandas as pd

from deconflict.demand.uncertainty import Uncertainty
from deconflict.experiments.paper import (
    LEVELS,
    TLS_MAC_PER_100K_FH,
    paper_risk_ratio,
    paper_tls_capacity,
    paper_value,
)
from deconflict.experiments.report_format import cap, fmt, num, pct
from deconflict.experiments.studies import COMPARISON_ROWS

METHODS = tuple(m for m, _ in COMPARISON_ROWS)
"""Methods of the comparison, in the paper's row order."""

COMPARISON_METRICS = (
    ("lowc_per_fh", "LoWC per flight hour", 1),
    ("mac_est_per_100k_fh", "Estimated MACs per 100,000 flight hours", 2),
    ("alerts_per_flight", "Alerts (speed-change advisories) per flight", 1),
    ("airborne_delay_s", "Airborne delay per flight (s)", 1),
    ("ground_delay_s", "Ground delay per flight (s)", 1),
)
"""Tables of §2: metric column, title, digits."""

POLICY_CAPACITIES = (None, 4, 7, 10)
"""Capacities of the shipped-policy table (None: no DCB)."""


def paper(method: str, metric: str, level: str) -> float:
    """The paper's value, NaN for an empty cell."""
    v = paper_value(method, metric, level)
    return math.nan if v is None else v


def cell(summary: pd.DataFrame, method: str, level: str, metric: str) -> tuple[float, float]:
    """Mean and 95 % CI half-width of ``metric`` (NaN, NaN where the row is missing)."""
    row = summary[(summary["method"] == method) & (summary["level"] == level)]
    if row.empty:
        return math.nan, math.nan
    r = row.iloc[0]
    return num(r[metric]), num(r.get(f"{metric}_ci95", math.nan))


def setup(res: dict[str, Any], folder: Path) -> dict[str, Any]:
    """Provenance (the runs' manifest), sizes, backend, wall time, P(MAC|NMAC) used."""
    meta = res["meta"]
    runs = meta.get("invocations") or []
    resumed = None
    if len(runs) >= 2:
        first = next((r for r in runs if r.get("computed_runs")), runs[0])
        resumed = {
            "n": len(runs),
            "wall_s": sum(r["wall_s"] for r in runs),
            "first_wall_s": first["wall_s"],
            "first_runs": first["computed_runs"],
        }
    return {
        "manifest": res["manifest"],
        "spec": meta["spec"],
        "p_mac_given": meta["spec"].get("p_mac"),
        # reproductions from before --departure-error have no uncertainty: the paper's none
        "uncertainty": Uncertainty(**(meta["spec"].get("uncertainty") or {})).label(),
        "p_measured": res["pmac"].get("p_mac_given_nmac"),
        "timings": [(k.replace("_", " "), v) for k, v in meta["timings_s"].items()],
        "total_s": sum(meta["timings_s"].values()),
        "resumed": resumed,
        "failures": folder / "failures.json",
    }


def findings(res: dict[str, Any]) -> list[tuple[str, bool | None, str]]:
    """The paper's qualitative findings (SPEC §6), each checked on our numbers: claim, holds
    (None: no numbers to check it on), the numbers."""
    comp, tls = res["comparison"], res["tls"]
    out: list[tuple[str, bool | None, str]] = []
    dcb_rows = [m for m, f in COMPARISON_ROWS if f.get("capacity") and f.get("tactical")]
    cells = []
    ok = True
    for method in dcb_rows:
        for level in LEVELS:
            v, _ = cell(comp, method, level, "mac_est_per_100k_fh")
            if math.isnan(v):
                continue
            ok &= v <= TLS_MAC_PER_100K_FH
            cells.append(f"{method} {level}: {fmt(v)}")
    out.append(
        (
            "DCB preconditioning brings every tactical method under the TLS "
            f"({TLS_MAC_PER_100K_FH})",
            ok if cells else None,
            "; ".join(cells),
        )
    )
    by = tls.set_index("tactical")
    if {"rule", "marl"} <= set(by.index):
        rule_c = num(by.loc["rule", "largest_capacity_meeting_tls"])
        marl_c = num(by.loc["marl", "largest_capacity_meeting_tls"])
        verdict = (
            None
            if math.isnan(marl_c) and math.isnan(rule_c)
            else ((0 if math.isnan(marl_c) else marl_c) > (0 if math.isnan(rule_c) else rule_c))
        )
        paper_c = {t: cap(paper_tls_capacity(t, TLS_MAC_PER_100K_FH)) for t in ("marl", "rule")}
        out.append(
            (
                "MARL meets the TLS at a higher capacity than rule-based",
                verdict,
                f"largest C meeting the TLS: MARL {cap(marl_c)}, rule {cap(rule_c)} "
                f"(paper: MARL {paper_c['marl']}, rule {paper_c['rule']})",
            )
        )
    rule, _ = cell(comp, "rule", "high", "mac_est_per_100k_fh")
    none, _ = cell(comp, "no intervention", "high", "mac_est_per_100k_fh")
    if not (math.isnan(rule) or math.isnan(none)):
        out.append(
            (
                "Rule-based without DCB is worse than no intervention at high density",
                rule > none,
                f"est. MAC {fmt(rule)} vs {fmt(none)} (risk ratio {rule / none:.2f}; "
                f"paper {fmt(paper_risk_ratio('rule', 'high'))})"
                if none
                else "",
            )
        )
    return out


def findings_rows(res: dict[str, Any]) -> list[list[str]]:
    """The findings as table rows: claim, verdict, numbers."""
    return [
        [claim, "n/a" if ok is None else ("**holds**" if ok else "**does not hold**"), detail]
        for claim, ok, detail in findings(res)
    ]


def tls_rows(res: dict[str, Any]) -> list[list[str]]:
    """Largest capacity meeting the TLS on both bases, its ground delay, the paper's."""
    paper_tls = res.get("paper_tls")
    by = paper_tls.set_index("tactical") if paper_tls is not None else None
    rows = []
    for _, r in res["tls"].iterrows():
        p = by.loc[r["tactical"]] if by is not None and r["tactical"] in by.index else None
        rows.append(
            [
                str(r["tactical"]),
                cap(r["largest_capacity_meeting_tls"]),
                "–" if p is None else cap(p["largest_capacity_meeting_tls"]),
                fmt(r["ground_delay_s_at_that_capacity"], digits=1),
                "–" if p is None else fmt(p["ground_delay_s_at_that_capacity"], digits=1),
                cap(r["paper_largest_capacity"]),
            ]
        )
    return rows


def per_level_header(first: str, columns: tuple[str, ...]) -> list[str]:
    """``first``, then for each level ``level: columns[0]``, ``columns[1:]``."""
    header = [first]
    for level in LEVELS:
        header += [f"{level}: {columns[0]}", *columns[1:]]
    return header


def comparison(res: dict[str, Any]) -> dict[str, Any]:
    """§2: one table per metric (ours ± CI, the paper's, Δ), and the risk ratios."""
    comp = res["comparison"]
    tables = []
    for metric, title, digits in COMPARISON_METRICS:
        rows = []
        for method in METHODS:
            row = [method]
            for level in LEVELS:
                v, ci = cell(comp, method, level, metric)
                ref = paper(method, metric, level)
                row += [fmt(v, ci, digits), fmt(ref, None, digits), pct(v, ref)]
            rows.append(row)
        tables.append({"title": title, "rows": rows})
    risk = [
        [m]
        + [fmt(cell(comp, m, lvl, "risk_ratio")[0]) for lvl in LEVELS]
        + [" / ".join(fmt(paper_risk_ratio(m, lvl)) for lvl in LEVELS)]
        for m in METHODS
    ]
    return {
        "header": per_level_header("method", ("ours", "paper", "Δ")),
        "tables": tables,
        "risk_rows": risk,
    }


def _by_capacity(
    sweep: pd.DataFrame, metric: str, with_paper: bool, empty: str = ""
) -> list[list[str]]:
    """One row per capacity: ``metric`` ± CI of each tactical method (and the paper's)."""
    methods = list(dict.fromkeys(sweep["tactical"]))
    rows = []
    for c, group in sweep.groupby("capacity"):
        row = [str(c)]
        for m in methods:
            r = group[group["tactical"] == m]
            if r.empty:
                row += [empty, empty] if with_paper else [empty]
                continue
            row.append(fmt(r[metric].iloc[0], r[f"{metric}_ci95"].iloc[0]))
            if with_paper:
                row.append(fmt(r[f"paper_{metric}"].iloc[0]))
        rows.append(row)
    return rows


def sweep(res: dict[str, Any]) -> dict[str, Any]:
    """§3: estimated MACs per capacity beside the paper's, and the ground delays."""
    table = res["sweep"]
    methods = list(dict.fromkeys(table["tactical"]))
    header = ["C"]
    for m in methods:
        header += [f"{m}: ours", "paper"]
    return {
        "header": header,
        "rows": _by_capacity(table, "mac_est_per_100k_fh", with_paper=True),
        "delay_rows": [
            [str(c), fmt(g["ground_delay_s"].iloc[0], digits=1)]
            for c, g in table.groupby("capacity")
        ],
    }


def encounters(res: dict[str, Any]) -> dict[str, Any]:
    """§4: LoWC encounters and estimated MACs from NMAC encounters, comparison and sweep."""
    comp, table = res["comparison"], res["sweep"]
    rows = []
    for method in METHODS:
        row = [method]
        for level in LEVELS:
            v, ci = cell(comp, method, level, "lowc_encounters_per_fh")
            e, eci = cell(comp, method, level, "mac_est_encounters_per_100k_fh")
            row += [fmt(v, ci, 1), fmt(e, eci)]
        rows.append(row)
    return {
        "header": per_level_header("method", ("LoWC enc./fh", "est. MAC (enc.)")),
        "rows": rows,
        "sweep_header": ["C", *dict.fromkeys(table["tactical"])],
        "sweep_rows": _by_capacity(table, "mac_est_encounters_per_100k_fh", with_paper=False),
    }


def sensitivity(res: dict[str, Any]) -> list[list[str]]:
    """§5: estimated MACs and ground delay with geometric and with the authors' ETAs."""
    rows = []
    for (method, _), group in res["sensitivity"].groupby(["method", "capacity"], sort=False):
        by = {eta: group[group["eta_mode"] == eta] for eta in ("geometry", "paper")}
        g, p = (None if r.empty else r.iloc[0] for r in by.values())
        rows.append(
            [
                str(method),
                "–" if g is None else fmt(g["mac_est_per_100k_fh"], g["mac_est_per_100k_fh_ci95"]),
                "–" if p is None else fmt(p["mac_est_per_100k_fh"], p["mac_est_per_100k_fh_ci95"]),
                "–" if g is None else fmt(g["ground_delay_s"], digits=1),
                "–" if p is None else fmt(p["ground_delay_s"], digits=1),
            ]
        )
    return rows


def mixture_tables(mixture: list[dict[str, Any]], method: str) -> str:
    """A mixture's conditions, one clause per network in the mixture's order: its capacities
    (``no DCB`` for none), then its demand levels and day generators where they are not just
    the defaults (high demand, the beta model), e.g. ``icm-paper-v1 milp C = 1, 7, no DCB (low,
    high demand; beta, poisson days); dfw-city-v1 no DCB (od days)``."""
    clauses = []
    for scenario in dict.fromkeys(str(m.get("scenario")) for m in mixture):
        rows = [m for m in mixture if str(m.get("scenario")) == scenario]
        caps = list(dict.fromkeys(m.get("capacity") for m in rows))
        numbers = ", ".join(str(c) for c in caps if c is not None)
        text = f"{method} C = {numbers}" if numbers else ""
        if None in caps:
            text = f"{text}, no DCB" if text else "no DCB"
        levels = list(dict.fromkeys(str(m.get("level")) for m in rows if m.get("level")))
        gens = list(dict.fromkeys(str(m.get("generator") or "beta") for m in rows))
        notes = []
        if levels not in ([], ["high"]):
            notes.append(f"{', '.join(levels)} demand")
        if gens != ["beta"]:
            notes.append(f"{', '.join(gens)} days")
        clauses.append(f"{scenario} {text}" + (f" ({'; '.join(notes)})" if notes else ""))
    return "; ".join(clauses)


def trained_on(training: dict[str, Any]) -> str:
    """``milp C = 7, delay term η_d = 0.05``: a policy's training tables and reward (a
    mixture's conditions, e.g. ``dfw-city-v1 no DCB (od days) from marl-c7, ...``)."""
    c = training.get("capacity")
    tables = "no DCB" if c is None else f"{training.get('dcb_method') or '?'} C = {c}"
    mixture = training.get("mixture")
    if mixture:
        tables = mixture_tables(mixture, training.get("dcb_method") or "?")
    if training.get("init_model"):
        tables += f" from {training['init_model']}"
    delay = float(training.get("delay_penalty") or 0.0)
    reward = f"delay term η_d = {delay:g}" if delay else "paper's reward"
    return f"{tables}, {reward}"


def policies(res: dict[str, Any]) -> list[list[str]]:
    """§6: estimated MACs of every shipped policy without DCB and at C = 4, 7, 10, and its
    airborne delay without DCB and at C = 7 (the default policy's rows have no model name)."""
    pol = res["policies"]
    rows = []
    for k, policy in enumerate(res["shipped_policies"]):
        name = policy["name"]
        group = pol[pol["model"].isna()] if k == 0 else pol[pol["model"] == name]
        cells = [f"`{name}`" + (" (default)" if k == 0 else ""), trained_on(policy)]
        delays = []
        for c in POLICY_CAPACITIES:
            r = group[group["capacity"].isna()] if c is None else group[group["capacity"] == c]
            if r.empty:
                cells.append("–")
                continue
            cells.append(
                fmt(r["mac_est_per_100k_fh"].iloc[0], r["mac_est_per_100k_fh_ci95"].iloc[0])
            )
            if c in (None, 7):
                delays.append(fmt(r["airborne_delay_s"].iloc[0], digits=1))
        cells.append(" / ".join(delays))
        rows.append(cells)
    return rows

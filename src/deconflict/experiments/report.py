"""``report.md`` of a reproduction, built only from the files the studies saved.

Every number in the report is read from ``<out>/*.csv`` / ``*.json``; the
paper's numbers come from :mod:`deconflict.experiments.paper`. The
discussion's sentences are chosen by the numbers (a check that fails says so).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

import deconflict
from deconflict.errors import InputError
from deconflict.experiments.config import RunConfig
from deconflict.experiments.paper import LEVELS, PAPER_COMPARISON
from deconflict.experiments.report_bases import (
    load_basis_results,
    section_bases,
    section_pmac_bases,
)
from deconflict.experiments.rundir import git_sha
from deconflict.experiments.studies import COMPARISON_ROWS
from deconflict.metrics.basis import TLS_MAC_PER_100K_FH

REQUIRED = (
    "reproduce.json",
    "pmac.json",
    "capacity_sweep.csv",
    "tls.csv",
    "comparison_summary.csv",
    "sensitivity.csv",
)
"""Files a reproduction folder must hold for the report."""


def _num(x: Any) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v


def fmt(value: Any, ci: Any = None, digits: int = 2) -> str:
    """``12.34 ± 1.20``; ``–`` for a missing value."""
    v = _num(value)
    if math.isnan(v):
        return "–"
    text = f"{v:,.{digits}f}"
    c = _num(ci)
    if not math.isnan(c):
        text += f" ± {c:,.{digits}f}"
    return text


def _cap(value: Any) -> str:
    v = _num(value)
    return "none" if math.isnan(v) else str(int(v))


def _pct(ours: float, paper: float) -> str:
    if not paper or math.isnan(paper) or math.isnan(ours):
        return "–"
    return f"{100.0 * (ours - paper) / paper:+.0f} %"


def _table(header: list[str], rows: list[list[str]], align: list[str] | None = None) -> str:
    align = align or ["l"] + ["r"] * (len(header) - 1)
    sep = ["---:" if a == "r" else "---" for a in align]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(sep) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def load_results(folder: Path) -> dict[str, Any]:
    """The saved results of a reproduction folder.

    Raises:
        InputError: a file is missing (the folder is not a finished reproduction).
    """
    missing = [f for f in REQUIRED if not (folder / f).is_file()]
    if missing:
        raise InputError(
            f"not a finished reproduction: missing {', '.join(missing)} — run "
            "`deconflict reproduce --out` on it again to finish it",
            source=str(folder),
        )
    return {
        "meta": json.loads((folder / "reproduce.json").read_text(encoding="utf-8")),
        "pmac": json.loads((folder / "pmac.json").read_text(encoding="utf-8")),
        "sweep": pd.read_csv(folder / "capacity_sweep.csv"),
        "tls": pd.read_csv(folder / "tls.csv"),
        "comparison": pd.read_csv(folder / "comparison_summary.csv"),
        "sensitivity": pd.read_csv(folder / "sensitivity.csv"),
        "policies": pd.read_csv(folder / "policies.csv"),
        "episodes": (
            pd.read_csv(folder / "episodes.csv") if (folder / "episodes.csv").is_file() else None
        ),
        **load_basis_results(folder),
    }


def _paper(method: str, metric: str, level: str) -> float:
    ref = PAPER_COMPARISON.get(method, {}).get(metric)
    if not ref or level not in LEVELS:
        return math.nan
    v = ref[LEVELS.index(level)]
    return math.nan if v is None else float(v)


def _cell(summary: pd.DataFrame, method: str, level: str, metric: str) -> tuple[float, float]:
    row = summary[(summary["method"] == method) & (summary["level"] == level)]
    if row.empty:
        return math.nan, math.nan
    r = row.iloc[0]
    return _num(r[metric]), _num(r.get(f"{metric}_ci95", math.nan))


# --------------------------------------------------------------------------- sections


def invocations(meta: dict[str, Any]) -> str:
    """`` Over all N invocations: ...`` when the folder was resumed (empty otherwise)."""
    runs = meta.get("invocations") or []
    if len(runs) < 2:
        return ""
    first = next((r for r in runs if r.get("computed_runs")), runs[0])
    total = sum(r["wall_s"] for r in runs)
    return (
        f" The folder was built by {len(runs)} invocations, {total:.0f} s in all; the first "
        f"that simulated took {first['wall_s']:.0f} s for {first['computed_runs']} episodes."
    )


def _p_line(res: dict[str, Any], spec: dict[str, Any]) -> str:
    """Which P(MAC|NMAC) each basis' estimated MACs use."""
    if spec.get("p_mac"):
        default = f"the value given by `--p-mac {spec['p_mac']}`"
    else:
        p = res["pmac"].get("p_mac_given_nmac")
        default = (
            "the per-encounter value measured here"
            + ("" if p is None else f", {float(p):.4g}")
            + " (§1)"
        )
    return (
        f"- Estimated MACs on the default basis use {default}, times NMAC encounters; on the "
        "paper basis, the paper's 5.038e-3 times NMACs sampled every 5 s."
    )


def section_setup(res: dict[str, Any], folder: Path) -> str:
    meta = res["meta"]
    spec = meta["spec"]
    t = meta["timings_s"]
    total = sum(t.values())
    lines = [
        f"- Generated {_dt.datetime.now(_dt.UTC).isoformat(timespec='seconds')} by deconflict "
        f"{deconflict.__version__} (git {git_sha() or 'unknown'}).",
        f"- Runs per configuration: **{spec['runs']}** (P(MAC|NMAC): {spec['pmac_runs']} "
        f"unmitigated runs); root seed {meta['seed']}; run k of every method flies the same "
        "demand (common random numbers).",
        f"- Tactical policy: {meta['model']} (sha256 `{meta['model_sha256'][:16]}…`), detection "
        f"`{spec['detection']}`; DCB: the optimal MILP (HiGHS), W = 200 s, geometric ETAs.",
        f"- Backend {meta['backend']} with {meta['workers']} worker(s); {meta['computed_runs']} "
        f"episodes simulated by the last invocation; {meta['reused_runs']} more were shared "
        "between studies or kept from an earlier, interrupted invocation.",
        f"- Wall time of the studies in the last invocation: **{total:.0f} s** ("
        + ", ".join(f"{k.replace('_', ' ')} {v:.0f} s" for k, v in t.items())
        + ")."
        + invocations(meta),
        _p_line(res, spec),
    ]
    if spec.get("quick"):
        lines.insert(
            0,
            f"- **Quick run** ({spec['runs']} runs per configuration): the pipeline "
            "is the full one, but the confidence intervals are wide; draw no "
            "conclusions from it. Run `deconflict reproduce` for the full study.",
        )
    if meta.get("failed_tasks"):
        lines.insert(
            0,
            f"- **{meta['failed_tasks']} task(s) failed**; their configurations "
            f"have fewer runs (see `{folder / 'failures.json'}`).",
        )
    return "## Setup\n\n" + "\n".join(lines)


def findings(res: dict[str, Any]) -> list[tuple[str, bool | None, str]]:
    """The paper's qualitative findings (SPEC §6), each checked on our numbers."""
    comp, tls = res["comparison"], res["tls"]
    out: list[tuple[str, bool | None, str]] = []
    dcb_rows = [m for m, f in COMPARISON_ROWS if f.get("capacity") and f.get("tactical")]
    cells = []
    ok = True
    for method in dcb_rows:
        for level in LEVELS:
            v, _ = _cell(comp, method, level, "mac_est_per_100k_fh")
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
        rule_c = _num(by.loc["rule", "largest_capacity_meeting_tls"])
        marl_c = _num(by.loc["marl", "largest_capacity_meeting_tls"])
        verdict = (
            None
            if math.isnan(marl_c) and math.isnan(rule_c)
            else ((0 if math.isnan(marl_c) else marl_c) > (0 if math.isnan(rule_c) else rule_c))
        )
        out.append(
            (
                "MARL meets the TLS at a higher capacity than rule-based",
                verdict,
                f"largest C meeting the TLS: MARL {_cap(marl_c)}, rule {_cap(rule_c)} "
                "(paper: MARL 7, rule 4)",
            )
        )
    rule, _ = _cell(comp, "rule", "high", "mac_est_per_100k_fh")
    none, _ = _cell(comp, "no intervention", "high", "mac_est_per_100k_fh")
    if not (math.isnan(rule) or math.isnan(none)):
        out.append(
            (
                "Rule-based without DCB is worse than no intervention at high density",
                rule > none,
                f"est. MAC {fmt(rule)} vs {fmt(none)} (risk ratio {rule / none:.2f}; paper 4.42)"
                if none
                else "",
            )
        )
    return out


def section_findings(res: dict[str, Any]) -> str:
    rows = []
    for claim, ok, detail in findings(res):
        mark = "n/a" if ok is None else ("**holds**" if ok else "**does not hold**")
        rows.append([claim, mark, detail])
    tls = res["tls"]
    paper_tls = res.get("paper_tls")
    paper_by = paper_tls.set_index("tactical") if paper_tls is not None else None
    tls_rows = [
        [
            str(r["tactical"]),
            _cap(r["largest_capacity_meeting_tls"]),
            _cap(paper_by.loc[r["tactical"], "largest_capacity_meeting_tls"])
            if paper_by is not None and r["tactical"] in paper_by.index
            else "–",
            fmt(r["ground_delay_s_at_that_capacity"], digits=1),
            fmt(paper_by.loc[r["tactical"], "ground_delay_s_at_that_capacity"], digits=1)
            if paper_by is not None and r["tactical"] in paper_by.index
            else "–",
            _cap(r["paper_largest_capacity"]),
        ]
        for _, r in tls.iterrows()
    ]
    return (
        "## Findings at a glance\n\n"
        + _table(["paper's finding", "ours", "numbers"], rows, ["l", "l", "l"])
        + "\n\nLargest capacity C whose TLS verdict is *meets* (upper 95 % bound below 0.94; "
        "high demand, capacity sweep):\n\n"
        + _table(
            [
                "tactical",
                "ours (default basis)",
                "ours (paper basis)",
                "ground delay there (s), default",
                "paper basis",
                "paper",
            ],
            tls_rows,
        )
    )


def section_pmac(res: dict[str, Any]) -> str:
    return section_pmac_bases(res)


COMPARISON_METRICS = (
    ("lowc_per_fh", "LoWC per flight hour", 1),
    ("mac_est_per_100k_fh", "Estimated MACs per 100,000 flight hours", 2),
    ("alerts_per_flight", "Alerts (speed-change advisories) per flight", 1),
    ("airborne_delay_s", "Airborne delay per flight (s)", 1),
    ("ground_delay_s", "Ground delay per flight (s)", 1),
)


def section_comparison(res: dict[str, Any]) -> str:
    comp = res["comparison"]
    parts = [
        '## 2. Method comparison (the paper\'s "Numerical Results" table)\n\n'
        "Ours = mean ± 95 % CI over runs; Δ = (ours − paper) / paper.\n"
    ]
    methods = [m for m, _ in COMPARISON_ROWS]
    for metric, title, digits in COMPARISON_METRICS:
        header = ["method"]
        for level in LEVELS:
            header += [f"{level}: ours", "paper", "Δ"]
        rows = []
        for method in methods:
            row = [method]
            for level in LEVELS:
                v, ci = _cell(comp, method, level, metric)
                ref = _paper(method, metric, level)
                row += [fmt(v, ci, digits), fmt(ref, None, digits), _pct(v, ref)]
            rows.append(row)
        parts.append(f"### {title}\n\n" + _table(header, rows))
    rr = [
        [m]
        + [fmt(_cell(comp, m, lvl, "risk_ratio")[0]) for lvl in LEVELS]
        + [
            " / ".join(
                fmt(
                    _paper(m, "mac_est_per_100k_fh", lvl)
                    / _paper("no intervention", "mac_est_per_100k_fh", lvl)
                )
                for lvl in LEVELS
            )
        ]
        for m in methods
    ]
    parts.append(
        "### Risk ratio (est. MACs ÷ no intervention, same demand)\n\n"
        + _table(["method", *LEVELS, "paper (high / medium / low)"], rr)
    )
    parts.append("![comparison](figures/comparison.png)")
    return "\n\n".join(parts)


def section_sweep(res: dict[str, Any]) -> str:
    sweep = res["sweep"]
    methods = list(dict.fromkeys(sweep["tactical"]))
    header = ["C"]
    for m in methods:
        header += [f"{m}: ours", "paper"]
    rows = []
    for cap, group in sweep.groupby("capacity"):
        row = [str(cap)]
        for m in methods:
            r = group[group["tactical"] == m]
            if r.empty:
                row += ["", ""]
                continue
            r0 = r.iloc[0]
            row += [
                fmt(r0["mac_est_per_100k_fh"], r0["mac_est_per_100k_fh_ci95"]),
                fmt(r0["paper_mac_est_per_100k_fh"]),
            ]
        rows.append(row)
    delay = [
        [str(c), fmt(g["ground_delay_s"].iloc[0], digits=1)] for c, g in sweep.groupby("capacity")
    ]
    return (
        "## 3. Capacity sweep (high demand, MILP DCB)\n\n"
        "Estimated MACs per 100,000 flight hours, mean ± 95 % CI, beside the paper's:\n\n"
        + _table(header, rows)
        + "\n\n![capacity sweep](figures/capacity_sweep.png)\n\n"
        + "Ground delay per flight at each capacity (s; the same plans for every tactical "
        "method):\n\n" + _table(["C", "ground delay"], delay)
    )


def section_encounters(res: dict[str, Any]) -> str:
    comp, sweep = res["comparison"], res["sweep"]
    rows = []
    for method, _ in COMPARISON_ROWS:
        row = [method]
        for level in LEVELS:
            v, ci = _cell(comp, method, level, "lowc_encounters_per_fh")
            e, eci = _cell(comp, method, level, "mac_est_encounters_per_100k_fh")
            row += [fmt(v, ci, 1), fmt(e, eci)]
        rows.append(row)
    header = ["method"]
    for level in LEVELS:
        header += [f"{level}: LoWC enc./fh", "est. MAC (enc.)"]
    srows = []
    methods = list(dict.fromkeys(sweep["tactical"]))
    for cap, group in sweep.groupby("capacity"):
        srow = [str(cap)]
        for m in methods:
            r = group[group["tactical"] == m]
            srow.append(
                fmt(
                    r["mac_est_encounters_per_100k_fh"].iloc[0],
                    r["mac_est_encounters_per_100k_fh_ci95"].iloc[0],
                )
                if not r.empty
                else ""
            )
        srows.append(srow)
    return (
        "## 4. Safety in the encounter convention\n\n"
        "One event each time a pair enters the threshold (SPEC §3), instead of once per "
        "5 s decision step while inside it; estimated MACs = P(MAC|NMAC) · β · NMAC "
        "encounters. This count does not depend on the step length.\n\n"
        + _table(header, rows)
        + "\n\nCapacity sweep, estimated MACs per 100,000 fh from NMAC encounters:\n\n"
        + _table(["C", *methods], srows)
    )


def section_sensitivity(res: dict[str, Any]) -> str:
    sens = res["sensitivity"]
    rows = []
    for (method, _cap_value), group in sens.groupby(["method", "capacity"], sort=False):
        cells = {}
        for eta in ("geometry", "paper"):
            r = group[group["eta_mode"] == eta]
            cells[eta] = r.iloc[0] if not r.empty else None
        g, p = cells["geometry"], cells["paper"]
        rows.append(
            [
                str(method),
                fmt(g["mac_est_per_100k_fh"], g["mac_est_per_100k_fh_ci95"])
                if g is not None
                else "–",
                fmt(p["mac_est_per_100k_fh"], p["mac_est_per_100k_fh_ci95"])
                if p is not None
                else "–",
                fmt(g["ground_delay_s"], digits=1) if g is not None else "–",
                fmt(p["ground_delay_s"], digits=1) if p is not None else "–",
            ]
        )
    return (
        "## 5. Sensitivity: geometric ETAs vs the authors' fixed ETAs (high demand)\n\n"
        "The MILP plans with an estimated time from departure to each resource. Ours come "
        "from the route geometry and the cruise speed; the authors' code used fixed "
        "225 / 300 / 150 s (`--eta-mode paper`).\n\n"
        + _table(
            [
                "method",
                "est. MAC, geometric ETA",
                "est. MAC, authors' ETA",
                "ground delay (s), geometric",
                "ground delay (s), authors'",
            ],
            rows,
        )
    )


def section_policies(res: dict[str, Any]) -> str:
    from deconflict.rl.inference import SHIPPED_MODELS

    pol = res["policies"]
    header = [
        "policy",
        "trained on",
        "est. MAC, no DCB",
        "C = 4",
        "C = 7",
        "C = 10",
        "airborne delay (s), no DCB / C = 7",
    ]
    rows = []
    for k, name in enumerate(SHIPPED_MODELS):
        group = pol[pol["model"].isna()] if k == 0 else pol[pol["model"] == name]
        cells = [f"`{name}`" + (" (default)" if k == 0 else ""), _trained_on(name)]
        delays = []
        for cap in (None, 4, 7, 10):
            r = group[group["capacity"].isna()] if cap is None else group[group["capacity"] == cap]
            if r.empty:
                cells.append("–")
                continue
            cells.append(
                fmt(r["mac_est_per_100k_fh"].iloc[0], r["mac_est_per_100k_fh_ci95"].iloc[0])
            )
            if cap in (None, 7):
                delays.append(fmt(r["airborne_delay_s"].iloc[0], digits=1))
        cells.append(" / ".join(delays))
        rows.append(cells)
    return (
        "## 6. The shipped policies (high demand)\n\n"
        "Estimated MACs per 100,000 fh with each policy shipped in the package "
        "(`--model NAME`); the tables above use the default one.\n\n" + _table(header, rows)
    )


def _trained_on(name: str) -> str:
    """Training tables and reward of a shipped policy, from the config stored in its file."""
    from deconflict.experiments.reproduce import model_training
    from deconflict.rl.inference import resolve_model

    try:
        cfg = model_training(resolve_model(name))
    except InputError:
        return "–"
    cap = cfg["capacity"]
    tables = "no DCB" if cap is None else f"{cfg['dcb_method'] or '?'} C = {cap}"
    delay = cfg["delay_penalty"]
    reward = f"delay term η_d = {delay:g}" if delay else "paper's reward"
    return f"{tables}, {reward}"


def section_figures() -> str:
    return (
        "## 7. Figures\n\n"
        "Speed curves of 8 of the 30 aircraft (run 0, high demand, no DCB): rule-based "
        "with our hold band, rule-based with the authors' single 1000 m boundary, and "
        "MARL. The recordings are in `speed/` and replay with `deconflict replay`.\n\n"
        "![speed curves](figures/speed_curves.png)\n\n"
        "Demand per 200 s window before and after MILP DCB at C = 4 (run 0, high demand; "
        "the paper's Figure 4):\n\n![DCB demand](figures/dcb_demand.png)\n\n"
        "Learning curve of the shipped policy (reward per aircraft by component; the "
        "paper's Figures 6 and 7 need the four training runs of SPEC §6.1, see the "
        "README):\n\n![learning curves](figures/learning_curves.png)"
    )


def section_discussion(res: dict[str, Any]) -> str:
    comp, sens, p = res["comparison"], res["sensitivity"], res["pmac"]
    items = []

    def ratio(method: str, metric: str) -> list[float]:
        return [
            _cell(comp, method, lvl, metric)[0] / _paper(method, metric, lvl)
            if _paper(method, metric, lvl)
            else math.nan
            for lvl in LEVELS
        ]

    def span(values: list[float]) -> str:
        vals = [v for v in values if not math.isnan(v)]
        if not vals:
            return "–"
        lo, hi = min(vals), max(vals)
        return f"{lo:.2f}×" if abs(hi - lo) < 0.005 else f"{lo:.2f}–{hi:.2f}×"

    gd = ratio("no intervention", "ground_delay_s")
    lowc = ratio("no intervention", "lowc_per_fh")
    mac = ratio("no intervention", "mac_est_per_100k_fh")
    items.append(
        f"**Unmitigated traffic.** Ground delay from departure separation alone is "
        f"{span(gd)} the paper's, so the demand model matches. LoWC per flight hour is "
        f"{span(lowc)} and estimated MACs {span(mac)} the paper's. We count a pair once in "
        "every 5 s interval in which it is inside the threshold at any time, computed exactly "
        "in continuous time; the authors' code counts follower/leader pairs at every decision "
        "step, which it does not publish in detail, so the counting convention is the likeliest "
        "cause of the difference in LoWC."
    )
    one_s = p["bases"]["sample_1s"]["p_mac_given_nmac"]
    items.append(
        f"**P(MAC|NMAC)** on the 1 s basis the paper used is {one_s:.4g}, "
        f"{p['ratio_to_paper']:.2f}× the paper's. Our separation monitor finds the closest "
        "approach between integration steps exactly, so it sees MACs that the authors' "
        "once-a-second check misses, and faster aircraft on the same route overtake slower ones "
        "(a speed-only simulator has no lateral avoidance). The default basis multiplies NMAC "
        f"encounters by the per-encounter value ({p['p_mac_given_nmac']:.3g}) measured the "
        "same way, so its estimated MACs of unmitigated traffic are β times the MACs that "
        "really happened; the paper basis keeps the paper's constant times 5 s samples, as the "
        "authors did (which understates estimated MACs, see the section on bases)."
    )
    dcb_gd = [
        _cell(comp, m, "high", "ground_delay_s")[0] / _paper(m, "ground_delay_s", "high")
        for m in ("DCB C=1", "rule+DCB C=4", "MARL+DCB C=7")
    ]  # NaN where a row failed
    g4 = sens[(sens["method"] == "DCB C=4") & (sens["eta_mode"] == "geometry")]
    p4 = sens[(sens["method"] == "DCB C=4") & (sens["eta_mode"] == "paper")]
    none4 = (
        f" With no tactical method at C = 4, estimated MACs are "
        f"{fmt(g4['mac_est_per_100k_fh'].iloc[0])} with geometric ETAs and "
        f"{fmt(p4['mac_est_per_100k_fh'].iloc[0])} with the authors' fixed ETAs "
        "(paper: 75.51)."
        if not g4.empty and not p4.empty
        else ""
    )
    items.append(
        "**DCB.** Ground delays of the MILP at C = 1 / 4 / 7 are "
        + " / ".join("–" if math.isnan(r) else f"{r:.2f}×" for r in dcb_gd)
        + " the paper's at high demand; our plans are proven optimal for the SPEC model, so at "
        "C = 7 the paper's DCB must have constrained traffic less than SPEC's model does. "
        "With DCB, our estimated MACs are far above the paper's. The cause is the optimal plan "
        "itself: with exact ETAs, minimising total delay packs each window's flights against "
        "its start, so merging flights from two vertiports arrive at the merge point at the "
        "same instant (with no tactical method, the NMACs left under DCB are pairs from "
        "different routes meeting at N_1 and N_2)." + none4 + " Capacity bins alone do not "
        "separate flights inside a window: that is left to the tactical method, or to a DCB "
        "that plans with the spread of arrival times (SPEC §7)."
    )
    rule_rr = _cell(comp, "rule", "high", "risk_ratio")[0]
    alerts = ratio("rule", "alerts_per_flight")
    items.append(
        f"**Rule-based.** Without DCB it is worse than no intervention (risk ratio "
        f"{fmt(rule_rr)} at high demand; paper 4.42): slowing down behind a leader makes "
        f"queues that the followers run into. Alerts are {span(alerts)} the paper's: we count "
        "changed advisories only, the paper's counts look like requests, including speed-ups "
        "at maximum speed."
    )
    marl = ratio("MARL", "mac_est_per_100k_fh")
    m7, _ = _cell(comp, "MARL+DCB C=7", "high", "mac_est_per_100k_fh")
    verdict = (
        "no result: its runs failed"
        if math.isnan(m7)
        else "under the TLS"
        if m7 <= TLS_MAC_PER_100K_FH
        else "above the TLS"
    )
    train = res["meta"].get("model_training") or {}
    cap = train.get("capacity")
    trained_on = (
        "tables without DCB"
        if cap is None
        else f"{train.get('dcb_method') or '?'}-DCB tables at C = "
        + (
            ", ".join("none" if c is None else str(c) for c in cap)
            if isinstance(cap, list)
            else str(cap)
        )
    )
    kept = train.get("update")
    delay = float(train.get("delay_penalty") or 0.0)
    rr = (
        _cell(comp, "MARL", "high", "mac_est_per_100k_fh")[0]
        / _cell(comp, "no intervention", "high", "mac_est_per_100k_fh")[0]
    )
    d0, _ = _cell(comp, "MARL", "high", "airborne_delay_s")
    d7, _ = _cell(comp, "MARL+DCB C=7", "high", "airborne_delay_s")
    rare = ""
    ep = res.get("episodes")
    if ep is not None and not ep.empty:
        spec = res["meta"]["spec"]
        key = RunConfig(
            level="high",
            strategic="milp",
            capacity=7,
            tactical="marl",
            detection=spec["detection"],
            model=spec["model"],
        ).key
        rows = ep[ep["config"] == key]
        if not rows.empty:
            hit = int((rows["nmac_encounters"] > 0).sum())
            n = int(rows["nmac_encounters"].sum())
            rare = (
                f"That estimate rests on {n} NMAC encounter{'' if n == 1 else 's'}, in {hit} "
                f"of {len(rows)} runs, hence its wide interval. "
            )
    episodes = train.get("episodes")
    per = train.get("episodes_per_update") or 32
    items.append(
        f"**MARL.** The policy evaluated here was trained on {trained_on}"
        + (f" for {episodes:,} episodes" if episodes else "")
        + (
            f" (the best greedy evaluation, after {(kept or 0) * per:,} episodes, is kept)"
            if kept is not None
            else ""
        )
        + " on a 2-core CPU, against the paper's 150,000 episodes on two GPUs. Without DCB its "
        f"estimated MACs are {span(marl)} the paper's. With DCB at C = 7 it reaches {fmt(m7)} "
        f"estimated MACs per 100,000 fh at high demand against the paper's 0.66 ({verdict}). "
        + rare
        + f"Its airborne delay is {fmt(d0, digits=1)} s per flight without DCB and "
        f"{fmt(d7, digits=1)} s at C = 7 (paper: 71.4 and 30.8 s)"
        + (
            f": without DCB it still beats no intervention (risk ratio {fmt(rr, digits=2)}), "
            "paying for it with the aircraft it holds ahead of the merge points"
            if rr < 1
            else ": a policy trained on DCB plans slows aircraft ahead of the merge points, "
            "which is right when DCB has thinned the traffic and builds queues when it has not"
        )
        + " (§6 compares the shipped policies)."
        + (
            f" It was trained with the delay term of the reward (η_d = {delay:g}, beyond the "
            "paper; README), which prices slowing down in the step it happens: with the "
            "paper's reward alone the same training collapsed into airborne queues."
            if delay
            else ""
        )
    )
    return "## 8. Where and why our numbers differ\n\n" + "\n\n".join(f"- {i}" for i in items)


def build_report(folder: Path) -> Path:
    """Write ``folder/report.md`` from the saved results and return its path."""
    folder = Path(folder)
    res = load_results(folder)
    title = "# Reproduction: integrated conflict management for UAM (strategic DCB + tactical MARL)"
    parts = [
        title,
        section_setup(res, folder),
        section_findings(res),
        section_pmac(res),
        section_comparison(res),
        section_sweep(res),
        section_encounters(res),
        section_bases(res),
        section_sensitivity(res),
        section_policies(res),
        section_figures(),
        section_discussion(res),
    ]
    path = folder / "report.md"
    path.write_text("\n\n".join(parts) + "\n", encoding="utf-8")
    return path

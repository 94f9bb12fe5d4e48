"""The paper's studies (SPEC §6) on the grid runner: P(MAC|NMAC), capacity sweep, comparison.

Each study is a list of :class:`RunConfig` run through :func:`run_grid`
into one shared :class:`EpisodeStore`, then summarised: one row per
configuration with the mean and 95 % CI of every metric. Studies that need
the same configuration share its episodes (``reproduce`` runs the comparison's
"rule+DCB C=4" once, as a point of the sweep).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import pandas as pd

from deconflict.demand.uncertainty import Uncertainty
from deconflict.errors import InputError
from deconflict.experiments.config import RunConfig
from deconflict.experiments.paper import (
    LEVELS,
    PAPER_COMPARISON,
    PAPER_SCENARIO,
    paper_sweep,
    paper_tls_capacity,
)
from deconflict.experiments.rundir import file_sha256
from deconflict.experiments.runner import Backend, EpisodeStore, TaskResult, run_grid
from deconflict.metrics.basis import (
    BASES,
    P_BASES,
    PAPER_P_MAC_GIVEN_NMAC,
    TLS_MAC_PER_100K_FH,
    Basis,
    MacModel,
    bootstrap_p,
)
from deconflict.metrics.summary import risk_ratio, summarize

ProgressHook = Callable[[str, int], Callable[[TaskResult], None]]
"""Given a description and the number of runs to compute, a callback for each finished task."""


@dataclass
class StudyContext:
    """Where a study's episodes go and how they are computed."""

    store: EpisodeStore
    backend: Backend
    seed: int = 0
    chunk: int = 10
    progress: ProgressHook | None = None
    failures: list[TaskResult] = field(default_factory=list)
    """Tasks that failed in any study run with this context (reported at the end)."""
    computed_runs: int = 0
    reused_runs: int = 0

    def episodes(self, configs: Sequence[RunConfig], runs: int, what: str) -> pd.DataFrame:
        """Episode rows of ``configs`` (runs 0 .. runs−1), computing the missing ones."""
        self.store.check_models(policy_fingerprints(configs))
        done = self.store.done(self.seed)
        todo = sum(1 for c in configs for k in range(runs) if (c.key, k) not in done)
        hook = self.progress(what, todo) if self.progress is not None and todo else None
        result = run_grid(configs, runs, self.seed, self.store, self.backend, self.chunk, hook)
        self.failures.extend(result.failures)
        self.computed_runs += result.computed_runs
        self.reused_runs += result.reused_runs
        return result.episodes


def policy_fingerprints(configs: Sequence[RunConfig]) -> dict[str, str]:
    """SHA-256 of the policy file behind each MARL configuration's ``model`` (``default``
    for the shipped default), as :meth:`EpisodeStore.check_models` takes them."""
    refs = {c.model for c in configs if c.tactical == "marl"}
    if not refs:
        return {}
    from deconflict.rl.inference import resolve_model

    out = {}
    for ref in refs:
        path = resolve_model(ref)
        if path.is_file():  # a missing file is reported by the task that needs it
            out["default" if ref is None else str(ref)] = file_sha256(path)
    return out


def config_summary(
    episodes: pd.DataFrame,
    configs: Sequence[RunConfig],
    mac: MacModel,
    basis: Basis = BASES["default"],
) -> pd.DataFrame:
    """One row per configuration that has episodes: its fields, the uncertainty it was flown
    under (``none`` or e.g. ``departures normal(0, 15 s), speed ±3 %``), runs, mean and CI of
    metrics on ``basis``, and its TLS verdict."""
    rows = []
    for config in configs:
        group = episodes[episodes["config"] == config.key] if not episodes.empty else episodes
        if group.empty:
            continue
        stats = summarize(group, mac, basis)
        rows.append({**config.columns(), "uncertainty": config.uncertainty.label(), **stats})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- P(MAC|NMAC)


def pmac_configs(
    level: str = "high",
    on_mac: str = "remove-both",
    scenario: str = "icm-paper-v1",
    uncertainty: Uncertainty | None = None,
) -> list[RunConfig]:
    """Unmitigated traffic: departure separation only, no tactical method."""
    return [
        RunConfig(
            level=level, on_mac=on_mac, scenario=scenario, uncertainty=uncertainty or Uncertainty()
        )
    ]


def pmac_estimate(episodes: pd.DataFrame, seed: int = 0, resamples: int = 2000) -> dict[str, Any]:
    """P(MAC|NMAC) on every basis of :data:`P_BASES`: MACs ÷ NMAC counts, pooled over runs,
    each with a percentile-bootstrap 95 % interval (whole runs resampled).

    The numerator is the same on every basis (the MACs that happened); the basis of the
    denominator is the basis the value may be multiplied with. ``p_mac_given_nmac`` at the top
    level is the default basis' (per encounter); ``ratio_to_paper`` compares the 1 s basis,
    the one the paper's 5.038e-3 was measured on.
    """
    mac = float(episodes["mac_encounters"].sum())
    bases: dict[str, dict[str, float | None]] = {}
    for name, column in P_BASES.items():
        nmac = float(episodes[column].sum())
        value = mac / nmac if nmac > 0 else None
        lo, hi = bootstrap_p(episodes, name, seed, resamples) if nmac > 0 else (None, None)
        bases[name] = {
            "p_mac_given_nmac": value,
            "ci95_low": lo,
            "ci95_high": hi,
            "mac": mac,
            "nmac": nmac,
        }
    default = bases[BASES["default"].p_measured_on]
    one_s = bases["sample_1s"]["p_mac_given_nmac"]
    if default["p_mac_given_nmac"] is None:
        raise InputError(
            "no NMAC in these runs: P(MAC|NMAC) cannot be estimated; run more episodes"
        )
    return {
        "p_mac_given_nmac": default["p_mac_given_nmac"],
        "ci95_low": default["ci95_low"],
        "ci95_high": default["ci95_high"],
        "basis": BASES["default"].p_measured_on,
        "bases": bases,
        "runs": float(len(episodes)),
        "mac_encounters": mac,
        "paper_p_mac_given_nmac": PAPER_P_MAC_GIVEN_NMAC,
        "paper_basis": "sample_1s",
        "ratio_to_paper": one_s / PAPER_P_MAC_GIVEN_NMAC if one_s else None,
    }


def run_pmac(
    ctx: StudyContext,
    runs: int = 200,
    level: str = "high",
    on_mac: str = "remove-both",
    scenario: str = "icm-paper-v1",
    uncertainty: Uncertainty | None = None,
) -> dict[str, Any]:
    """Estimate P(MAC|NMAC) on every basis from ``runs`` unmitigated episodes (flown under
    ``uncertainty``, the study's, so that P is measured on the traffic it is applied to)."""
    configs = pmac_configs(level, on_mac, scenario, uncertainty)
    episodes = ctx.episodes(configs, runs, "P(MAC|NMAC)")
    if episodes.empty:
        raise InputError("the P(MAC|NMAC) runs all failed: nothing to estimate from")
    from deconflict.airspace import load_scenario

    return {
        **pmac_estimate(episodes, ctx.seed),
        "level": level,
        "on_mac": on_mac,
        "scenario": load_scenario(scenario).name,
        "seed": ctx.seed,
        "uncertainty": (uncertainty or Uncertainty()).label(),
    }


# --------------------------------------------------------------------------- capacity sweep


def sweep_configs(
    capacities: Sequence[int],
    tacticals: Sequence[str],
    level: str = "high",
    strategic: str = "milp",
    detection: str = "forward",
    model: str | None = None,
    on_mac: str = "remove-both",
    uncertainty: Uncertainty | None = None,
    scenario: str = PAPER_SCENARIO,
    generator: str = "beta",
) -> list[RunConfig]:
    """Every (capacity, tactical method), smallest capacity first (slowest plans start first)."""
    shared = _shared(scenario, generator, detection, on_mac, uncertainty)
    return [
        _point(model, level=level, strategic=strategic, capacity=c, tactical=t, **shared)
        for c in capacities
        for t in tacticals
    ]


def _shared(
    scenario: str, generator: str, detection: str, on_mac: str, uncertainty: Uncertainty | None
) -> dict[str, Any]:
    """The RunConfig fields every point of a sweep or comparison shares."""
    return {
        "scenario": scenario,
        "generator": generator,
        "detection": detection,
        "on_mac": on_mac,
        "uncertainty": uncertainty or Uncertainty(),
    }


def _point(model: str | None, **fields: Any) -> RunConfig:
    """One grid point; the policy file is kept for MARL points only."""
    return RunConfig(model=model if fields.get("tactical") == "marl" else None, **fields)


def tls_capacities(
    summary: pd.DataFrame, tls: float = TLS_MAC_PER_100K_FH, paper: bool = True
) -> pd.DataFrame:
    """Per tactical method: largest C whose verdict is "meets" (upper 95 % bound below the
    TLS), whether every smaller C meets it too, the capacities left undecided and (if
    ``paper``: the paper's network was flown) the paper's largest C."""
    rows = []
    for tactical, group in summary.groupby("tactical", sort=False):
        group = group.sort_values("capacity")
        meets = group["tls_verdict"] == "meets"
        caps = group["capacity"].astype(int).to_numpy()
        largest = int(caps[meets.to_numpy()].max()) if meets.any() else None
        below = caps[caps <= largest] if largest is not None else caps[:0]
        all_below = bool(meets[group["capacity"].isin(below)].all()) if largest else False
        rows.append(
            {
                "tactical": tactical,
                "largest_capacity_meeting_tls": largest,
                "all_smaller_meet_tls": all_below,
                "ground_delay_s_at_that_capacity": (
                    float(group.loc[group["capacity"] == largest, "ground_delay_s"].iloc[0])
                    if largest is not None
                    else None
                ),
                "undecided_capacities": ",".join(
                    str(c) for c in caps[(group["tls_verdict"] == "undecided").to_numpy()]
                ),
                "paper_largest_capacity": paper_tls_capacity(str(tactical), tls) if paper else None,
            }
        )
    return pd.DataFrame(rows)


def sweep_table(summary: pd.DataFrame, paper: bool = True) -> pd.DataFrame:
    """The sweep as a tidy table with the paper's value beside ours (None unless ``paper``:
    the paper's numbers are of its own network)."""
    cols = [
        "tactical",
        "capacity",
        "runs",
        "mac_est_per_100k_fh",
        "mac_est_per_100k_fh_ci95",
        "mac_est_encounters_per_100k_fh",
        "mac_est_encounters_per_100k_fh_ci95",
        "mac_est_upper95_per_100k_fh",
        "tls_verdict",
        "tls_runs_needed",
        "lowc_per_fh",
        "nmac_per_fh",
        "ground_delay_s",
        "airborne_delay_s",
        "alerts_per_flight",
        "commands_per_flight",
    ]
    table = summary[cols].copy()
    table.insert(0, "basis", summary["basis"])
    table.insert(1, "uncertainty", summary["uncertainty"])
    table["capacity"] = table["capacity"].astype(int)
    table["paper_mac_est_per_100k_fh"] = [
        paper_sweep(str(t), int(c)) if paper else None
        for t, c in zip(table["tactical"], table["capacity"], strict=True)
    ]
    return table


# --------------------------------------------------------------------------- comparison


COMPARISON_ROWS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("no intervention", {}),
    ("rule", {"tactical": "rule"}),
    ("MARL", {"tactical": "marl"}),
    ("DCB C=1", {"strategic": "milp", "capacity": 1}),
    ("rule+DCB C=4", {"tactical": "rule", "strategic": "milp", "capacity": 4}),
    ("MARL+DCB C=7", {"tactical": "marl", "strategic": "milp", "capacity": 7}),
)
"""The six methods of the paper's comparison table: label, RunConfig fields."""


def comparison_configs(
    levels: Sequence[str] = LEVELS,
    detection: str = "forward",
    model: str | None = None,
    on_mac: str = "remove-both",
    uncertainty: Uncertainty | None = None,
    scenario: str = PAPER_SCENARIO,
    generator: str = "beta",
) -> list[RunConfig]:
    """The six methods at every demand level, level by level."""
    shared = _shared(scenario, generator, detection, on_mac, uncertainty)
    return [
        _point(model, level=level, **fields, **shared)
        for level in levels
        for _, fields in COMPARISON_ROWS
    ]


def add_risk_ratio(summary: pd.DataFrame) -> pd.DataFrame:
    """Risk ratio of each row: its est. MAC ÷ that of no intervention at the same level."""
    out = summary.copy()
    base = out[out["method"] == "no intervention"].set_index("level")["mac_est_per_100k_fh"]
    out["risk_ratio"] = [
        risk_ratio(m, float(base[lvl])) if lvl in base.index else float("nan")
        for m, lvl in zip(out["mac_est_per_100k_fh"], out["level"], strict=True)
    ]
    return out


def comparison_table(summary: pd.DataFrame, with_paper: bool = True) -> pd.DataFrame:
    """Tidy rows (method, level, metric): ours, its CI, the paper's, difference and ratio
    (the paper's None unless ``with_paper``: its numbers are of its own network)."""
    rows = []
    for _, row in summary.iterrows():
        paper = PAPER_COMPARISON.get(str(row["method"]), {}) if with_paper else {}
        for metric in (
            "lowc_per_fh",
            "mac_est_per_100k_fh",
            "alerts_per_flight",
            "airborne_delay_s",
            "ground_delay_s",
            "lowc_encounters_per_fh",
            "mac_est_encounters_per_100k_fh",
            "commands_per_flight",
            "risk_ratio",
        ):
            ours = float(row[metric])
            ci = float(row.get(f"{metric}_ci95", float("nan")))
            ref = paper.get(metric)
            level_ref = ref[LEVELS.index(row["level"])] if ref and row["level"] in LEVELS else None
            rows.append(
                {
                    "basis": row["basis"],
                    "method": row["method"],
                    "level": row["level"],
                    "metric": metric,
                    "ours": ours,
                    "ci95": ci,
                    "paper": level_ref,
                    "difference": ours - level_ref if level_ref is not None else None,
                    "ratio": ours / level_ref if level_ref else None,
                }
            )
    return pd.DataFrame(rows)

"""Studies as objects: each declares its configurations, runs them through the grid runner and
saves its result tables (and figure) into a folder.

``deconflict experiment <study>`` builds one study from its options, runs it and prints what it
returns; ``deconflict reproduce`` is a list of them (:func:`~deconflict.experiments.reproduce.
reproduction_studies`). The summaries and tables themselves are computed by
:mod:`deconflict.experiments.studies`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import pandas as pd

from deconflict.demand.uncertainty import Uncertainty
from deconflict.experiments.config import RunConfig
from deconflict.experiments.paper import LEVELS, PAPER_COMPARISON, PAPER_SCENARIO, PAPER_SWEEP
from deconflict.experiments.rundir import save_figure, write_json, write_table
from deconflict.experiments.speed import run_speed_curves
from deconflict.experiments.studies import (
    COMPARISON_ROWS,
    StudyContext,
    add_risk_ratio,
    comparison_configs,
    comparison_table,
    config_summary,
    run_pmac,
    sweep_configs,
    sweep_table,
    tls_capacities,
)
from deconflict.metrics.basis import BASES, TLS_MAC_PER_100K_FH, Basis, MacModel


class Study(Protocol):
    """What every study offers."""

    @property
    def name(self) -> str:
        """What the progress bar and the timings call it."""
        ...

    def run(self, ctx: StudyContext, mac: MacModel, folder: Path) -> dict[str, Any]:
        """Compute (or reuse) the episodes, save the results into ``folder``, return them."""
        ...


@dataclass(frozen=True)
class PmacStudy:
    """P(MAC|NMAC) on every basis from unmitigated runs (``pmac.json``)."""

    runs: int = 200
    level: str = "high"
    on_mac: str = "remove-both"
    scenario: str = "icm-paper-v1"
    file: str = "pmac.json"
    name: str = "pmac"
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    """ETA uncertainty of the runs (off by default)."""

    def run(self, ctx: StudyContext, mac: MacModel, folder: Path) -> dict[str, Any]:
        est = run_pmac(ctx, self.runs, self.level, self.on_mac, self.scenario, self.uncertainty)
        write_json(folder / self.file, est)
        return {"pmac": est}


@dataclass(frozen=True)
class GridStudy:
    """A list of configurations summarised on a basis into one CSV (``file``)."""

    configs: tuple[RunConfig, ...]
    runs: int
    file: str
    name: str
    basis: Basis = BASES["default"]

    def run(self, ctx: StudyContext, mac: MacModel, folder: Path) -> dict[str, Any]:
        episodes = ctx.episodes(self.configs, self.runs, self.name)
        summary = config_summary(episodes, self.configs, mac, self.basis)
        write_table(folder / self.file, summary)
        return {"summary": summary}


@dataclass(frozen=True)
class SweepStudy:
    """Estimated MACs against DCB capacity per tactical method, with TLS verdicts
    (``capacity_sweep.csv``, ``tls.csv``, the figure)."""

    capacities: tuple[int, ...]
    tacticals: tuple[str, ...]
    runs: int = 30
    level: str = "high"
    detection: str = "forward"
    model: str | None = None
    basis: Basis = BASES["default"]
    on_mac: str | None = None
    figure: Path | None = None
    """Where to draw the figure (None: ``folder/capacity_sweep.png``)."""
    name: str = "capacity sweep"
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    """ETA uncertainty of every configuration's runs (off by default)."""
    scenario: str = PAPER_SCENARIO
    """Built-in scenario name or network file (the paper's values are shown on its own only)."""
    generator: str = "beta"
    """Demand generator of every configuration (``od``: the scenario's OD model, per run)."""
    strategic: str = "milp"
    """DCB planner of every point (``milp`` or ``heuristic``)."""

    def configs(self) -> list[RunConfig]:
        return sweep_configs(
            self.capacities,
            self.tacticals,
            self.level,
            strategic=self.strategic,
            detection=self.detection,
            model=self.model,
            on_mac=self.on_mac or self.basis.on_mac,
            uncertainty=self.uncertainty,
            scenario=self.scenario,
            generator=self.generator,
        )

    def run(self, ctx: StudyContext, mac: MacModel, folder: Path) -> dict[str, Any]:
        configs = self.configs()
        episodes = ctx.episodes(configs, self.runs, f"{self.name} ({self.basis.name})")
        summary = config_summary(episodes, configs, mac, self.basis)
        if summary.empty:
            return {"summary": summary}
        paper = self.scenario == PAPER_SCENARIO
        table = sweep_table(summary, paper)
        tls = tls_capacities(summary, paper=paper)
        write_table(folder / "capacity_sweep.csv", table)
        write_table(folder / "tls.csv", tls)
        from deconflict.plots.studies import capacity_sweep_figure

        figure = capacity_sweep_figure(
            table,
            TLS_MAC_PER_100K_FH,
            ("" if paper else f"{self.scenario}, ")
            + ("OD-model days" if self.generator == "od" else f"{self.level} demand")
            + ("" if self.strategic == "milp" else f", {self.strategic} DCB")
            + f", {self.runs} runs per point, {self.basis.name} basis, "
            f"P(MAC|NMAC) = {mac.require(self.basis).value:.4g}"
            + ("" if not self.uncertainty.active else f"; {self.uncertainty.label()}"),
            paper=PAPER_SWEEP if paper else None,
        )
        save_figure(figure, self.figure or folder / "capacity_sweep.png", dpi=130)
        return {"summary": summary, "table": table, "tls": tls}


@dataclass(frozen=True)
class ComparisonStudy:
    """The paper's six-method table at each demand level (``comparison_summary.csv``,
    ``comparison.csv``, the figure)."""

    runs: int = 30
    levels: tuple[str, ...] = LEVELS
    detection: str = "forward"
    model: str | None = None
    basis: Basis = BASES["default"]
    on_mac: str | None = None
    figure: Path | None = None
    """Where to draw the figure (None: ``folder/comparison.png``)."""
    draw: bool = True
    name: str = "comparison"
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    """ETA uncertainty of every configuration's runs (off by default)."""
    scenario: str = PAPER_SCENARIO
    """Built-in scenario name or network file (the paper's values are shown on its own only)."""
    generator: str = "beta"
    """Demand generator of every configuration (``od``: the scenario's OD model, per run)."""

    def configs(self) -> list[RunConfig]:
        return comparison_configs(
            self.levels,
            self.detection,
            self.model,
            self.on_mac or self.basis.on_mac,
            self.uncertainty,
            self.scenario,
            self.generator,
        )

    def run(self, ctx: StudyContext, mac: MacModel, folder: Path) -> dict[str, Any]:
        configs = self.configs()
        episodes = ctx.episodes(configs, self.runs, f"{self.name} ({self.basis.name})")
        summary = add_risk_ratio(config_summary(episodes, configs, mac, self.basis))
        if summary.empty:
            return {"summary": summary}
        write_table(folder / "comparison_summary.csv", summary)
        paper = self.scenario == PAPER_SCENARIO
        table = comparison_table(summary, paper)
        write_table(folder / "comparison.csv", table)
        if self.draw:
            from deconflict.plots.studies import comparison_figure

            figure = comparison_figure(
                summary,
                [m for m, _ in COMPARISON_ROWS],
                list(self.levels),
                paper=PAPER_COMPARISON if paper else None,
                paper_levels=LEVELS,
            )
            save_figure(figure, self.figure or folder / "comparison.png", dpi=130)
        return {"summary": summary, "table": table}


SPREAD_METRICS = ("mac_est_per_100k_fh", "lowc_per_fh", "airborne_delay_s", "alerts_per_flight")
"""Metrics whose spread over the shipped policies is tabulated."""


@dataclass(frozen=True)
class MarlSpreadStudy:
    """The comparison's MARL rows with every shipped policy (``marl_policies.csv``,
    ``marl_spread.csv``)."""

    runs: int = 30
    levels: tuple[str, ...] = LEVELS
    detection: str = "forward"
    basis: Basis = BASES["default"]
    models: tuple[str, ...] = field(default_factory=lambda: _shipped())
    name: str = "MARL spread over policies"
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    """ETA uncertainty of every configuration's runs (off by default)."""

    def configs(self) -> list[RunConfig]:
        """The default policy as ``model=None``, so its episodes are the comparison's."""
        out = []
        for level in self.levels:
            for _, fields in COMPARISON_ROWS:
                if fields.get("tactical") != "marl":
                    continue
                for k, name in enumerate(self.models):
                    out.append(
                        RunConfig(
                            level=level,
                            detection=self.detection,
                            on_mac=self.basis.on_mac,
                            model=None if k == 0 else name,
                            uncertainty=self.uncertainty,
                            **fields,
                        )
                    )
        return out

    def run(self, ctx: StudyContext, mac: MacModel, folder: Path) -> dict[str, Any]:
        configs = self.configs()
        episodes = ctx.episodes(configs, self.runs, f"{self.name} ({self.basis.name})")
        per_policy = config_summary(episodes, configs, mac, self.basis)
        write_table(folder / "marl_policies.csv", per_policy)
        spread = marl_spread(per_policy, self.models[0])
        write_table(folder / "marl_spread.csv", spread)
        return {"summary": per_policy, "spread": spread}


def _shipped() -> tuple[str, ...]:
    from deconflict.rl.inference import SHIPPED_MODELS

    return tuple(SHIPPED_MODELS)


def marl_spread(summary: pd.DataFrame, default_model: str | None = None) -> pd.DataFrame:
    """Per (level, method): the number of policies, min / median / max of each metric of
    :data:`SPREAD_METRICS` over them, and how many policies meet, fail or leave undecided the
    TLS. Rows without a model name flew ``default_model`` (the default shipped policy unless
    given)."""
    default_model = default_model or _shipped()[0]
    rows = []
    for (level, method), group in summary.groupby(["level", "method"], sort=False):
        row: dict[str, Any] = {
            "basis": group["basis"].iloc[0],
            "level": level,
            "method": method,
            "policies": len(group),
            "models": " ".join(
                str(m) if isinstance(m, str) else default_model for m in group["model"]
            ),
        }
        for metric in SPREAD_METRICS:
            values = group[metric].astype(float)
            row[f"{metric}_min"] = values.min()
            row[f"{metric}_median"] = values.median()
            row[f"{metric}_max"] = values.max()
        for verdict in ("meets", "fails", "undecided"):
            row[f"tls_{verdict}"] = int((group["tls_verdict"] == verdict).sum())
        rows.append(row)
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class SpeedCurvesStudy:
    """Speed against time of a few aircraft, rule-based (ours and the authors') vs MARL
    (recordings in ``folder/<method>/``, the figure)."""

    seed: int = 0
    run_index: int = 0
    level: str = "high"
    aircraft: int = 8
    detection: str = "forward"
    model: str | None = None
    name: str = "speed curves"

    def run(self, ctx: StudyContext, mac: MacModel, folder: Path) -> dict[str, Any]:
        path = run_speed_curves(
            folder,
            self.seed,
            self.run_index,
            self.level,
            self.aircraft,
            self.detection,
            self.model,
        )
        return {"figure": path}


def run_studies(
    ctx: StudyContext, studies: Sequence[Study], mac: MacModel, folder: Path
) -> dict[str, float]:
    """Run ``studies`` in order into ``folder``; the wall time of each, by name."""
    import time

    timings: dict[str, float] = {}
    for study in studies:
        t = time.perf_counter()
        study.run(ctx, mac, folder)
        timings[study.name] = timings.get(study.name, 0.0) + time.perf_counter() - t
    return timings

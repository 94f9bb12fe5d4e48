"""The strategic frontier (issue 12 part 5): mean ground delay against estimated MACs for every
strategic planner × tactical method × ETA uncertainty × demand level.

The planners are data: a tuple of :class:`PlannerEntry` (label, family, method, options). The
default grid (:func:`default_planners`) is window DCB at C = 1..11, time spacing at several s
and conflict-free (first come, first served) at several D; any other planner — a robust
variant of one of these, a new method — is one more entry, given in Python or in a planners
file (:func:`load_planners`), with no change here: its options are the fields of
:class:`~deconflict.strategic.options.StrategicOptions`, checked by :class:`RunConfig` like
``simulate``'s.

Every point is flown once, with collisions ending both flights (the default basis' mode), and
summarised on both bases: the paper basis counts the same episodes the authors' way (5 s
samples, the paper's P(MAC|NMAC)); it does not re-fly them with the follower deleted at a
MAC, which would change the traffic only after a collision.
"""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from deconflict.demand.uncertainty import Uncertainty
from deconflict.errors import InputError
from deconflict.experiments.config import RunConfig
from deconflict.experiments.paper import LEVELS
from deconflict.experiments.rundir import save_figure, write_table
from deconflict.experiments.studies import StudyContext
from deconflict.metrics.basis import BASES, TLS_MAC_PER_100K_FH, MacModel
from deconflict.metrics.summary import summarize

FRONTIER_UNCERTAINTY = Uncertainty("normal", 0.0, 15.0, 0.03)
"""The uncertain half of the default grid: departures N(0, 15 s), speed factor σ = 3 %."""
DEFAULT_CAPACITIES = tuple(range(1, 12))
"""Window DCB capacities of the default grid (the capacity sweep's)."""
DEFAULT_SPACINGS_S = (5.0, 10.0, 15.0, 20.0, 30.0)
"""Minimum time spacings of the default grid [s]."""
DEFAULT_DISTANCES_M = (150.0, 300.0, 500.0, 1000.0)
"""Conflict-free separation distances of the default grid [m] (NMAC, 2×NMAC, well clear, …)."""


@dataclass(frozen=True)
class PlannerEntry:
    """One strategic configuration of the frontier: a planner and its options."""

    label: str
    """How tables and figures name it, e.g. ``DCB C=7``, ``spacing 15 s``; unique in a
    grid (it names the point)."""
    family: str
    """Planner family, e.g. ``window DCB``, ``spacing``: the figure gives each family its
    marker."""
    method: str
    """Strategic method (:data:`~deconflict.strategic.options.STRATEGIC_METHODS`)."""
    capacity: int | None = None
    """Window DCB capacity C; None = none."""
    options: tuple[tuple[str, Any], ...] = ()
    """Further StrategicOptions fields, (name, value) pairs."""

    def run_config(self, **fields: Any) -> RunConfig:
        """This planner with the other RunConfig ``fields`` (level, tactical, …)."""
        return RunConfig(
            strategic=self.method,
            capacity=self.capacity,
            strategic_options=self.options,
            **fields,
        )

    @property
    def options_text(self) -> str:
        """The options as ``name=value`` pairs (empty without any)."""
        parts = [f"capacity={self.capacity}"] if self.capacity is not None else []
        return " ".join(
            parts + [f"{k}={v:g}" if _is_num(v) else f"{k}={v}" for k, v in self.options]
        )


def _is_num(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def default_planners(
    capacities: Sequence[int] = DEFAULT_CAPACITIES,
    spacings_s: Sequence[float] = DEFAULT_SPACINGS_S,
    distances_m: Sequence[float] = DEFAULT_DISTANCES_M,
) -> tuple[PlannerEntry, ...]:
    """Window DCB (the optimal MILP) at each C, spacing (online heuristic, no window capacity)
    at each s, conflict-free (first come, first served) at each D."""
    dcb = tuple(PlannerEntry(f"DCB C={c}", "window DCB", "milp", capacity=c) for c in capacities)
    spacing = tuple(
        PlannerEntry(f"spacing {s:g} s", "spacing", "heuristic", options=(("min_spacing_s", s),))
        for s in spacings_s
    )
    free = tuple(
        PlannerEntry(
            f"conflict-free {d:g} m",
            "conflict-free",
            "conflict-free-online",
            options=(("min_distance_m", d),),
        )
        for d in distances_m
    )
    return dcb + spacing + free


def load_planners(path: Path) -> tuple[PlannerEntry, ...]:
    """Planner entries from a TOML file, one ``[[planner]]`` table each::

        [[planner]]
        label = "robust spacing 10 s"   # required, unique
        family = "robust spacing"       # default: the method
        method = "heuristic"            # required
        capacity = 7                    # optional
        min_spacing_s = 10.0            # any other key: a StrategicOptions field

    Every entry is checked (method, option names and values) before any run starts.
    """
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("planners file does not exist", source=str(path)) from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"cannot read the planners file: {exc}", source=str(path)) from None
    unknown = set(data) - {"planner"}
    tables = data.get("planner", [])
    if unknown or not isinstance(tables, list) or not tables:
        raise InputError(
            "a planners file holds [[planner]] tables only (label, method, family, capacity, "
            "StrategicOptions fields)",
            source=str(path),
        )
    out = []
    for k, table in enumerate(tables):
        entry = dict(table)
        label, method = entry.pop("label", None), entry.pop("method", None)
        if not isinstance(label, str) or not isinstance(method, str):
            raise InputError(f"[[planner]] {k + 1} needs a label and a method", source=str(path))
        family = str(entry.pop("family", method))
        capacity = entry.pop("capacity", None)
        planner = PlannerEntry(label, family, method, capacity, tuple(entry.items()))
        try:
            planner.run_config()
        except (InputError, TypeError) as exc:
            raise InputError(f"[[planner]] '{label}': {exc}", source=str(path)) from None
        out.append(planner)
    return tuple(out)


def check_planners(planners: Sequence[PlannerEntry]) -> None:
    """Labels must be unique (they name the points)."""
    seen: set[str] = set()
    for p in planners:
        if p.label in seen:
            raise InputError(f"two planners are called '{p.label}': give each its own label")
        seen.add(p.label)
    if not planners:
        raise InputError("no strategic planner in the frontier grid")


@dataclass(frozen=True)
class FrontierPoint:
    """One point of the grid: the planner entry and the configuration flown."""

    planner: PlannerEntry
    config: RunConfig


@dataclass(frozen=True)
class FrontierStudy:
    """Ground delay against estimated MACs over planners × tactical methods × uncertainty ×
    demand levels (``frontier.csv``, ``frontier_best.csv``, ``frontier_<level>.png``)."""

    planners: tuple[PlannerEntry, ...] = field(default_factory=default_planners)
    tacticals: tuple[str, ...] = ("none", "rule", "marl")
    levels: tuple[str, ...] = LEVELS
    uncertainties: tuple[Uncertainty, ...] = (Uncertainty(), FRONTIER_UNCERTAINTY)
    runs: int = 30
    detection: str = "forward"
    model: str | None = None
    on_mac: str = "remove-both"
    figures: Path | None = None
    """Folder of the figures (None: the study folder)."""
    name: str = "strategic frontier"

    def points(self) -> list[FrontierPoint]:
        """Every point, level by level; the slowest planners (smallest C) first in each."""
        check_planners(self.planners)
        return [
            FrontierPoint(
                planner,
                planner.run_config(
                    level=level,
                    tactical=tactical,
                    detection=self.detection,
                    model=self.model if tactical == "marl" else None,
                    on_mac=self.on_mac,
                    uncertainty=noise,
                ),
            )
            for level in self.levels
            for noise in self.uncertainties
            for planner in self.planners
            for tactical in self.tacticals
        ]

    def run(self, ctx: StudyContext, mac: MacModel, folder: Path) -> dict[str, Any]:
        points = self.points()
        episodes = ctx.episodes([p.config for p in points], self.runs, self.name)
        table = frontier_table(episodes, points, mac)
        if table.empty:
            return {"frontier": table}
        best = frontier_best(table)
        write_table(folder / "frontier.csv", table)
        write_table(folder / "frontier_best.csv", best)
        from deconflict.plots.frontier import frontier_figure

        figures = self.figures or folder
        for level in dict.fromkeys(table["level"]):
            rows = table[table["level"] == level]
            title = f"{level} demand, {self.runs} runs per point, default basis"
            figure = frontier_figure(rows, TLS_MAC_PER_100K_FH, title)
            save_figure(figure, figures / f"frontier_{level}.png", dpi=130)
        return {"frontier": table, "best": best}


POINT_METRICS = (
    "ground_delay_s",
    "airborne_delay_s",
    "lowc_per_fh",
    "nmac_per_fh",
    "alerts_per_flight",
    "commands_per_flight",
)
"""Metrics of every point (default basis), each with its 95 % CI half-width."""
BASIS_METRICS = (
    "mac_est_per_100k_fh",
    "mac_est_per_100k_fh_ci95",
    "mac_est_upper95_per_100k_fh",
    "mac_est_lower95_per_100k_fh",
    "tls_verdict",
    "tls_runs_needed",
    "tls_nmac_count",
)
"""Estimated MACs and TLS verdict, once per basis (columns suffixed ``_default``, ``_paper``)."""


def frontier_table(
    episodes: pd.DataFrame, points: Sequence[FrontierPoint], mac: MacModel
) -> pd.DataFrame:
    """One row per point that has episodes: planner, tactical, uncertainty, level, runs, the
    :data:`POINT_METRICS` and, per basis, the :data:`BASIS_METRICS`."""
    rows = []
    for point in points:
        if episodes.empty:
            break
        group = episodes[episodes["config"] == point.config.key]
        if group.empty:
            continue
        c, p = point.config, point.planner
        row: dict[str, Any] = {
            "level": c.level,
            "uncertainty": c.uncertainty.label(),
            "planner": p.label,
            "family": p.family,
            "strategic": p.method,
            "options": p.options_text,
            "tactical": c.tactical,
        }
        for basis in BASES.values():
            stats = summarize(group, mac, basis)
            if basis.name == "default":
                row["runs"] = int(stats["runs"])
                for m in POINT_METRICS:
                    row[m], row[f"{m}_ci95"] = stats[m], stats[f"{m}_ci95"]
            for m in BASIS_METRICS:
                row[f"{m}_{basis.name}"] = stats[m]
        row["config"] = c.key
        rows.append(row)
    return pd.DataFrame(rows)


GROUP = ("level", "uncertainty", "tactical")
"""A row of ``frontier_best.csv`` per these, per basis."""


def frontier_best(table: pd.DataFrame, tls: float = TLS_MAC_PER_100K_FH) -> pd.DataFrame:
    """Per basis × level × uncertainty × tactical method: the least-delay planner whose TLS
    verdict is *meets* (status ``meets``); when none meets it, the nearest miss (status
    ``none meets``): the lowest upper 95 % bound, least delay among equal bounds."""
    rows = []
    for basis in BASES:
        verdict, upper = f"tls_verdict_{basis}", f"mac_est_upper95_per_100k_fh_{basis}"
        for key, group in table.groupby(list(GROUP), sort=False):
            meets = group[group[verdict] == "meets"]
            if not meets.empty:
                status, pick = "meets", meets.sort_values("ground_delay_s", kind="stable")
            else:
                status = "none meets"
                pick = group.sort_values([upper, "ground_delay_s"], kind="stable")
            r = pick.iloc[0]
            rows.append(
                {
                    "basis": basis,
                    **dict(zip(GROUP, key, strict=True)),
                    "status": status,
                    "points": len(group),
                    "points_meeting_tls": len(meets),
                    "planner": r["planner"],
                    "family": r["family"],
                    "ground_delay_s": r["ground_delay_s"],
                    "ground_delay_s_ci95": r["ground_delay_s_ci95"],
                    "airborne_delay_s": r["airborne_delay_s"],
                    "mac_est_per_100k_fh": r[f"mac_est_per_100k_fh_{basis}"],
                    "mac_est_upper95_per_100k_fh": r[upper],
                    "tls_verdict": r[verdict],
                    "tls_runs_needed": r[f"tls_runs_needed_{basis}"],
                    "runs": r["runs"],
                    "tls": tls,
                }
            )
    return pd.DataFrame(rows)

"""One configuration of a study: demand, strategic method, tactical method — plain and picklable.

A :class:`RunConfig` travels to worker processes (local pool or Ray) and is
rebuilt there into a :class:`~deconflict.experiments.montecarlo.MonteCarloSpec`.
Its :attr:`~RunConfig.key` names it in result tables, so two studies that
need the same configuration (the comparison's "rule+DCB C=4" is a point of
the capacity sweep) share its episodes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from deconflict.demand.uncertainty import Uncertainty
from deconflict.errors import InputError
from deconflict.experiments.experiment import (
    DemandConfig,
    ExperimentConfig,
    SimConfig,
    StrategicOptions,
    TacticalOptions,
)

if TYPE_CHECKING:
    from deconflict.experiments.montecarlo import MonteCarloSpec

_OWN_OPTIONS = ("capacity", "eta_mode")
"""StrategicOptions fields that RunConfig carries as its own fields (one way to give each)."""


@dataclass(frozen=True)
class RunConfig:
    """Everything that decides the episodes of one configuration, except the seed."""

    level: str = "high"
    """Demand level (``high``, ``medium``, ``low``)."""
    strategic: str = "separation"
    """Strategic method, one of :data:`~deconflict.strategic.options.STRATEGIC_METHODS`."""
    capacity: int | None = None
    """DCB capacity C (flights per window per resource); None without DCB."""
    strategic_options: tuple[tuple[str, Any], ...] = ()
    """Further :class:`~deconflict.strategic.options.StrategicOptions` fields as (name, value)
    pairs, e.g. ``(("min_spacing_s", 15.0),)``: spacing, a conflict-free distance, or the
    options of a planner added later, so a study can name any planner and its options without
    a field here. Sorted by name; part of the key only when given (keys made before it
    existed stay valid)."""
    tactical: str = "none"
    """Tactical method: ``none``, ``rule`` or ``marl``."""
    detection: str = "forward"
    """Intruder detection of the tactical method."""
    scenario: str = "icm-paper-v1"
    """Built-in scenario name or network file."""
    generator: str = "beta"
    """Departure-time generator."""
    flights_per_route: int = 10
    """Flights per route and episode."""
    eta_mode: str = "geometry"
    """DCB time-to-resource estimate."""
    model: str | None = None
    """Learned policy file for ``marl``; None = the shipped one."""
    rule_preset: str | None = None
    """Rule-based preset (``default``, ``paper``); None = the default."""
    on_mac: str = "remove-both"
    """What happens at a MAC (:data:`~deconflict.sim.simulator.ON_MAC_MODES`)."""
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    """ETA uncertainty of the flown departures and speeds (off by default). Part of the key
    only when it is on, so episodes flown without it are never reused for a configuration
    with it (nor the reverse), and keys made before it existed stay valid."""
    record_trajectories: bool = False
    """Record positions and speeds (speed curves); not part of the key."""

    def __post_init__(self) -> None:
        options = tuple(sorted(dict(self.strategic_options).items()))
        if len(options) != len(self.strategic_options):
            raise InputError(f"strategic options {self.strategic_options!r} name a field twice")
        object.__setattr__(self, "strategic_options", options)
        known = {f.name for f in dataclasses.fields(StrategicOptions)} - set(_OWN_OPTIONS)
        for name, _ in options:
            if name not in known:
                own = f" (give it as RunConfig.{name})" if name in _OWN_OPTIONS else ""
                raise InputError(
                    f"unknown strategic option '{name}'{own}: use one of {', '.join(sorted(known))}"
                )
        # Every other check lives in the experiment configuration, so the error is the same
        # as `simulate`'s for the same options.
        self.experiment(runs=1, seed=0)

    @property
    def dcb(self) -> bool:
        """Whether a capacity-constrained DCB plans the releases."""
        return self.capacity is not None

    @property
    def label(self) -> str:
        """Method name as the paper writes it, e.g. ``rule+DCB C=4``, ``DCB C=1``, ``MARL``;
        other planners by name and options, e.g. ``rule+conflict-free-online
        min_distance_m=150.0``."""
        tactical = {"none": "", "rule": "rule", "marl": "MARL"}.get(self.tactical, self.tactical)
        if self.rule_preset not in (None, "default") and self.tactical == "rule":
            tactical = f"rule ({self.rule_preset})"
        # a planner's own options follow its name (none for the paper's methods: labels
        # made before the options existed stay the same)
        extra = "".join(f" {name}={value}" for name, value in self.strategic_options)
        if not self.dcb and self.strategic == "separation" and not extra:
            return tactical or "no intervention"
        if self.dcb:
            dcb = "DCB" if self.strategic == "milp" else f"DCB-{self.strategic}"
            plan = f"{dcb} C={self.capacity}{extra}"
        else:
            plan = f"{self.strategic}{extra}"
        return f"{tactical}+{plan}" if tactical else plan

    @property
    def key(self) -> str:
        """Stable text naming the configuration in tables: every field but trajectories, the
        strategic options (``strategic.NAME=VALUE``) only when given, and the uncertainty (each
        of its fields) only when it is on."""
        parts = [f"{name}={value}" for name, value in self._plain_fields().items()]
        parts += [f"strategic.{name}={value}" for name, value in self.strategic_options]
        if self.uncertainty.active:
            parts += [
                f"uncertainty.{f.name}={getattr(self.uncertainty, f.name)}"
                for f in dataclasses.fields(self.uncertainty)
            ]
        return ";".join(parts)

    def _plain_fields(self) -> dict[str, Any]:
        """The scalar fields of the key and of the episode rows, by name."""
        skip = ("record_trajectories", "uncertainty", "strategic_options")
        return {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in skip
        }

    def columns(self) -> dict[str, Any]:
        """The fields that go into every episode row, plus ``config`` (the key) and ``method``.

        The strategic options and the uncertainty are in the key only, so the columns of
        ``episodes.csv`` stay the same whether or not a study uses them (rows are appended to
        one shared file)."""
        return {"config": self.key, "method": self.label, **self._plain_fields()}

    def experiment(self, runs: int, seed: int, batch_size: int | None = None) -> ExperimentConfig:
        """This configuration as an :class:`ExperimentConfig` of ``runs`` runs."""
        return ExperimentConfig(
            scenario=self.scenario,
            demand=DemandConfig(
                level=self.level, generator=self.generator, flights_per_route=self.flights_per_route
            ),
            strategic_method=self.strategic,
            strategic=StrategicOptions(
                capacity=self.capacity, eta_mode=self.eta_mode, **dict(self.strategic_options)
            ),
            tactical_method=self.tactical,
            tactical=TacticalOptions(
                detection=self.detection,
                model=Path(self.model) if self.model else None,
                preset=self.rule_preset,
            ),
            sim=SimConfig(record_trajectories=self.record_trajectories, on_mac=self.on_mac),
            uncertainty=self.uncertainty,
            runs=runs,
            seed=seed,
            batch_size=batch_size or max(runs, 1),
        )

    def spec(
        self, runs: int, seed: int, first_run: int = 0, batch_size: int | None = None
    ) -> MonteCarloSpec:
        """Runs ``first_run ..`` of this configuration (builds planner and policy here)."""
        return self.experiment(runs, seed, batch_size).build(first_run=first_run)

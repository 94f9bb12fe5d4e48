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
from deconflict.experiments.experiment import (
    DemandConfig,
    ExperimentConfig,
    SimConfig,
    StrategicOptions,
    TacticalOptions,
)

if TYPE_CHECKING:
    from deconflict.experiments.montecarlo import MonteCarloSpec


@dataclass(frozen=True)
class RunConfig:
    """Everything that decides the episodes of one configuration, except the seed."""

    level: str = "high"
    """Demand level (``high``, ``medium``, ``low``)."""
    strategic: str = "separation"
    """Strategic method: ``separation`` (Δ only), ``milp`` or ``heuristic``."""
    capacity: int | None = None
    """DCB capacity C (flights per window per resource); None without DCB."""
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
        # Every check lives in the experiment configuration, so the error is the same as
        # `simulate`'s for the same options.
        self.experiment(runs=1, seed=0)

    @property
    def dcb(self) -> bool:
        """Whether a capacity-constrained DCB plans the releases."""
        return self.capacity is not None

    @property
    def label(self) -> str:
        """Method name as the paper writes it, e.g. ``rule+DCB C=4``, ``DCB C=1``, ``MARL``."""
        tactical = {"none": "", "rule": "rule", "marl": "MARL"}.get(self.tactical, self.tactical)
        if self.rule_preset not in (None, "default") and self.tactical == "rule":
            tactical = f"rule ({self.rule_preset})"
        if not self.dcb:
            return tactical or "no intervention"
        dcb = "DCB" if self.strategic == "milp" else f"DCB-{self.strategic}"
        return f"{tactical}+{dcb} C={self.capacity}" if tactical else f"{dcb} C={self.capacity}"

    @property
    def key(self) -> str:
        """Stable text naming the configuration in tables: every field but trajectories, and
        the uncertainty (each of its fields) only when it is on."""
        parts = [f"{name}={value}" for name, value in self._plain_fields().items()]
        if self.uncertainty.active:
            parts += [
                f"uncertainty.{f.name}={getattr(self.uncertainty, f.name)}"
                for f in dataclasses.fields(self.uncertainty)
            ]
        return ";".join(parts)

    def _plain_fields(self) -> dict[str, Any]:
        """The scalar fields of the key and of the episode rows, by name."""
        skip = ("record_trajectories", "uncertainty")
        return {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in skip
        }

    def columns(self) -> dict[str, Any]:
        """The fields that go into every episode row, plus ``config`` (the key) and ``method``.

        The uncertainty is in the key only, so the columns of ``episodes.csv`` stay the same
        whether or not a study uses it (rows are appended to one shared file)."""
        return {"config": self.key, "method": self.label, **self._plain_fields()}

    def experiment(self, runs: int, seed: int, batch_size: int | None = None) -> ExperimentConfig:
        """This configuration as an :class:`ExperimentConfig` of ``runs`` runs."""
        return ExperimentConfig(
            scenario=self.scenario,
            demand=DemandConfig(
                level=self.level, generator=self.generator, flights_per_route=self.flights_per_route
            ),
            strategic_method=self.strategic,
            strategic=StrategicOptions(capacity=self.capacity, eta_mode=self.eta_mode),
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

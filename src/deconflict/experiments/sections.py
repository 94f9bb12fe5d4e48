"""The ``[demand]`` and ``[metrics]`` sections of an experiment configuration
(:mod:`deconflict.experiments.experiment`), each checked when it is made."""

from __future__ import annotations

from dataclasses import dataclass

from deconflict.checks import BETA, FLIGHTS_PER_ROUTE, INTERVAL_S
from deconflict.demand.levels import DEMAND_LEVELS_S, GENERATOR_NAMES, OD_GENERATOR
from deconflict.errors import InputError
from deconflict.metrics.basis import ACAS_X_RISK_RATIO, BASES


@dataclass(frozen=True)
class DemandConfig:
    """Where each run's flights come from."""

    level: str | None = "high"
    """Demand level (``high``, ``medium``, ``low``); ignored when ``interval_s`` is given."""
    interval_s: float | None = None
    """Custom mean inter-departure time λ per route [s]."""
    generator: str = "beta"
    """Departure-time generator (``beta``, ``poisson``, ``uniform``), or ``od``: each run draws a
    day of the scenario's origin-destination demand model (``<scenario>.demand.toml``), and
    ``level``, ``interval_s`` and ``flights_per_route`` are unused."""
    flights_per_route: int = 10
    """Flights per route and run."""
    files: tuple[str, ...] = ()
    """Demand CSVs instead of a generator: one file is flown by every run, several by one run
    each."""

    def __post_init__(self) -> None:
        if self.interval_s is None and self.level not in DEMAND_LEVELS_S:
            raise InputError(
                f"unknown demand level '{self.level}': use one of {', '.join(DEMAND_LEVELS_S)} "
                "or give interval_s"
            )
        INTERVAL_S.check("interval_s (--interval)", self.interval_s)
        FLIGHTS_PER_ROUTE.check("flights_per_route (--flights-per-route)", self.flights_per_route)
        if self.generator not in GENERATOR_NAMES:
            raise InputError(
                f"unknown demand generator '{self.generator}' (--generator): use one of "
                f"{', '.join(GENERATOR_NAMES)}"
            )
        if self.files and self.generator == OD_GENERATOR:
            raise InputError(
                "--generator od draws each run's day from the scenario's demand model; with "
                "--demand files there is nothing to draw: give one or the other"
            )


@dataclass(frozen=True)
class MetricsConfig:
    """How the safety numbers are counted and estimated."""

    basis: str = "default"
    """Basis of the safety numbers (:data:`~deconflict.metrics.basis.BASES`)."""
    p_mac: str | None = None
    """P(MAC|NMAC) override (``--p-mac`` text); None = the value stored with the scenario."""
    beta: float = ACAS_X_RISK_RATIO
    """ACAS X risk ratio β."""

    def __post_init__(self) -> None:
        if self.basis not in BASES:
            raise InputError(f"unknown basis '{self.basis}': use one of {', '.join(BASES)}")
        BETA.check("beta (--beta)", self.beta)

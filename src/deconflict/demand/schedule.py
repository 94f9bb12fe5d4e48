"""Flight schedules as arrays, and the demand generators of SPEC §1."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from deconflict.airspace.network import Network
from deconflict.demand.levels import DEMAND_LEVELS_S
from deconflict.errors import InputError


@dataclass(frozen=True)
class Schedule:
    """One flight schedule table: every flight of one episode, as parallel arrays.

    Flights are stored sorted by (route, scheduled departure) so that per-origin
    departure order is the array order within a route.
    """

    flight_id: np.ndarray
    """Flight names, shape (n,) [str]."""
    route: np.ndarray
    """Route index into ``Network.routes``, shape (n,) [int]."""
    scheduled_departure_s: np.ndarray
    """Scheduled departure S_f, shape (n,) [s]."""
    cruise_speed_mps: np.ndarray | None
    """Cruise speed per flight, shape (n,) [m/s]; ``None`` = draw per episode from the network."""

    def __post_init__(self) -> None:
        n = len(self.flight_id)
        if len(self.route) != n or len(self.scheduled_departure_s) != n:
            raise ValueError("Schedule arrays must have equal length")
        if self.cruise_speed_mps is not None and len(self.cruise_speed_mps) != n:
            raise ValueError("Schedule arrays must have equal length")

    def __len__(self) -> int:
        return len(self.flight_id)

    def with_cruise_speeds(self, network: Network, rng: np.random.Generator) -> Schedule:
        """This schedule with every flight's cruise speed set (drawn if missing)."""
        if self.cruise_speed_mps is not None:
            return self
        speeds = rng.choice(np.asarray(network.aircraft.cruise_speeds_mps), size=len(self))
        return Schedule(self.flight_id, self.route, self.scheduled_departure_s, speeds)

    def sorted(self) -> Schedule:
        """Copy sorted by (route, scheduled departure, flight id)."""
        order = np.lexsort((self.flight_id, self.scheduled_departure_s, self.route))
        speeds = None if self.cruise_speed_mps is None else self.cruise_speed_mps[order]
        return Schedule(
            self.flight_id[order], self.route[order], self.scheduled_departure_s[order], speeds
        )


def _beta(rng: np.random.Generator, n: int, interval_s: float) -> np.ndarray:
    # SPEC §1 / the authors' code: sorted Beta(2, 4) samples scaled to n·λ seconds.
    return np.sort(rng.beta(2.0, 4.0, size=n) * n * interval_s)


def _poisson(rng: np.random.Generator, n: int, interval_s: float) -> np.ndarray:
    # A Poisson process of rate 1/λ: exponential gaps, first departure one gap after t = 0.
    return np.cumsum(rng.exponential(interval_s, size=n))


def _uniform(rng: np.random.Generator, n: int, interval_s: float) -> np.ndarray:
    return np.sort(rng.uniform(0.0, n * interval_s, size=n))


GENERATORS: dict[str, Callable[[np.random.Generator, int, float], np.ndarray]] = {
    "beta": _beta,
    "poisson": _poisson,
    "uniform": _uniform,
}
"""Departure-time generators: (rng, flights per route, λ [s]) -> sorted times [s]."""


def generate_schedule(
    network: Network,
    rng: np.random.Generator,
    *,
    generator: str = "beta",
    interval_s: float = DEMAND_LEVELS_S["high"],
    flights_per_route: int = 10,
) -> Schedule:
    """Draw one schedule table: ``flights_per_route`` flights on every route.

    Args:
        network: the route network.
        rng: source of randomness (departure times and cruise speeds).
        generator: one of :data:`GENERATORS`.
        interval_s: mean inter-departure time λ per route [s].
        flights_per_route: flights on each route.
    """
    if generator not in GENERATORS:
        raise InputError(
            f"unknown demand generator '{generator}': use one of {', '.join(GENERATORS)}"
        )
    if flights_per_route < 1:
        raise InputError(f"flights per route must be >= 1 (got {flights_per_route})")
    draw = GENERATORS[generator]
    times: list[np.ndarray] = []
    routes: list[np.ndarray] = []
    ids: list[str] = []
    for r, route in enumerate(network.routes):
        times.append(draw(rng, flights_per_route, interval_s))
        routes.append(np.full(flights_per_route, r))
        ids.extend(f"{route.id}{k:03d}" for k in range(flights_per_route))
    n = len(ids)
    speeds = rng.choice(np.asarray(network.aircraft.cruise_speeds_mps), size=n)
    return Schedule(
        np.array(ids, dtype=object),
        np.concatenate(routes).astype(np.int64),
        np.round(np.concatenate(times), 3),
        speeds,
    )

"""City demand: an origin-destination matrix and a time-of-day profile (TOML).

Format::

    description = "gravity model ..."
    duration_s = 10800                 # the period the matrix covers [s]
    profile = [0.5, 0.8, 1.2, 1.0]     # relative departure rate in equal bins of the period

    [od.DFW]                           # flights over the period, origin DFW
    LCO = 60
    ATT = 40

Each origin-destination count is flown on the network's route from that origin to that
destination (exactly one must exist). The count is exact; every departure time is drawn
independently from the profile (a bin with probability proportional to its weight, then
uniform inside it), so the same seed gives the same day.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from deconflict.airspace.network import Network
from deconflict.airspace.textfile import read_text, shown
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError

MAX_DURATION_S = 7 * 86_400.0
"""Longest period an OD matrix may cover [s] (a week)."""
MAX_FLIGHTS = 1_000_000
"""Most flights an OD matrix may ask for in all."""
_KEYS = {"description", "duration_s", "profile", "od"}


@dataclass(frozen=True)
class ODDemand:
    """An origin-destination matrix over a period, with its time-of-day profile."""

    duration_s: float
    """Length of the period [s]; departures lie in [0, duration_s)."""
    profile: tuple[float, ...]
    """Relative departure rate of each of the equal bins of the period (>= 0, not all 0)."""
    flights: dict[tuple[str, str], int]
    """Flights over the period per (origin, destination)."""
    description: str = ""
    """Where the numbers come from."""

    @property
    def total(self) -> int:
        """Flights over the period."""
        return sum(self.flights.values())


def load_od_demand(path: str | Path) -> ODDemand:
    """Read an OD demand TOML file.

    Raises:
        InputError: naming the file and key: not TOML, an unknown key, a count that is not a
            non-negative integer, a profile that is empty, negative or all zero.
    """
    src = str(path)
    try:
        data = tomllib.loads(read_text(Path(path), "demand model"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not a valid TOML file: {exc}", src) from exc
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise InputError(
            f"unknown key {shown(unknown[0])}; allowed: {', '.join(sorted(_KEYS))}", src
        )
    for key in ("duration_s", "profile", "od"):
        if key not in data:
            raise InputError(f"missing key '{key}'", src)
    duration = data["duration_s"]
    if not _real(duration) or not 0 < duration <= MAX_DURATION_S:
        raise InputError(
            f"'duration_s' must be a number in (0, {MAX_DURATION_S:.0f}] s (got {shown(duration)})",
            src,
        )
    profile = data["profile"]
    if (
        not isinstance(profile, list)
        or not profile
        or not all(_real(w) and w >= 0 for w in profile)
        or not any(w > 0 for w in profile)
    ):
        raise InputError(
            "'profile' must be a non-empty list of numbers >= 0, not all 0 (relative "
            "departure rates of equal bins)",
            src,
        )
    flights = _matrix(data["od"], src)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise InputError("'description' must be a string", src)
    return ODDemand(float(duration), tuple(float(w) for w in profile), flights, description)


def _real(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _matrix(raw: Any, src: str) -> dict[tuple[str, str], int]:
    if not isinstance(raw, Mapping):
        raise InputError("'od' must be a table of origins ([od.ORIGIN])", src)
    out: dict[tuple[str, str], int] = {}
    for origin, row in raw.items():
        if not isinstance(row, Mapping):
            raise InputError(f"'od.{origin}' must be a table: destination = flights", src)
        for dest, n in row.items():
            if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= MAX_FLIGHTS:
                raise InputError(
                    f"'od.{origin}.{dest}' must be a whole number of flights from 0 to "
                    f"{MAX_FLIGHTS} (got {shown(n)})",
                    src,
                )
            out[(origin, dest)] = n
    if not 0 < sum(out.values()) <= MAX_FLIGHTS:
        raise InputError(f"the matrix must ask for 1 to {MAX_FLIGHTS} flights in all", src)
    return out


def scenario_od_model_path(scenario: str | Path) -> Path:
    """Where the origin-destination demand model stored with ``scenario`` is
    (``<name>.demand.toml``), for ``--generator od``.

    Raises:
        InputError: the scenario has none.
    """
    from deconflict.airspace.scenarios import demand_model_path

    path = demand_model_path(scenario)
    if path is None:
        raise InputError(
            f"--generator od needs an origin-destination demand model beside the scenario "
            f"('{scenario}' has no <name>.demand.toml; dfw-city-v1 ships one, and "
            "`deconflict scenario demand --help` describes the format)"
        )
    return path


def scenario_od_model(scenario: str | Path) -> ODDemand:
    """The origin-destination demand model stored with ``scenario`` (see
    :func:`scenario_od_model_path`)."""
    return load_od_demand(scenario_od_model_path(scenario))


def generate_od_schedule(
    demand: ODDemand, network: Network, rng: np.random.Generator, source: str = "<demand>"
) -> Schedule:
    """One day of the OD matrix on ``network``: exact counts, profile-drawn departure times.

    Flight ids are ``<route>.<k>``; cruise speeds are drawn from the network's aircraft.

    Raises:
        InputError: an origin-destination pair with no route, or with more than one.
    """
    by_od: dict[tuple[str, str], list[int]] = {}
    for k, route in enumerate(network.routes):
        by_od.setdefault((route.origin, route.destination), []).append(k)
    weights = np.asarray(demand.profile) / sum(demand.profile)
    bin_s = demand.duration_s / len(weights)
    ids: list[str] = []
    routes: list[np.ndarray] = []
    times: list[np.ndarray] = []
    for (origin, dest), n in demand.flights.items():
        found = by_od.get((origin, dest), [])
        if len(found) != 1:
            what = "no route" if not found else f"{len(found)} routes"
            raise InputError(
                f"'od.{origin}.{dest}': network '{network.name}' has {what} from '{origin}' "
                f"to '{dest}'; an OD pair needs exactly one",
                source,
            )
        bins = rng.choice(len(weights), size=n, p=weights)
        times.append((bins + rng.random(n)) * bin_s)
        routes.append(np.full(n, found[0], dtype=np.int64))
        rid = network.routes[found[0]].id
        ids += [f"{rid}.{j:04d}" for j in range(n)]
    speeds = rng.choice(np.asarray(network.aircraft.cruise_speeds_mps), size=len(ids))
    schedule = Schedule(
        np.array(ids, dtype=object),
        np.concatenate(routes),
        np.round(np.concatenate(times), 3),
        speeds,
    )
    return schedule.sorted()


def peak_airborne(schedule: Schedule, network: Network) -> tuple[int, float]:
    """(most flights airborne at once, when [s]) of the nominal trajectories: departure at the
    scheduled time, cruise speed all the way (no delay, no acceleration phase)."""
    if schedule.cruise_speed_mps is None:
        raise ValueError("peak_airborne needs cruise speeds (Schedule.with_cruise_speeds)")
    lengths = np.array([r.length_m for r in network.routes])[schedule.route]
    start = schedule.scheduled_departure_s
    end = start + lengths / schedule.cruise_speed_mps
    t = np.concatenate([start, end])
    step = np.concatenate([np.ones(len(start)), -np.ones(len(end))])
    order = np.lexsort((step, t))  # at equal times an arrival (-1) frees its slot first
    count = np.cumsum(step[order])
    k = int(np.argmax(count))
    return int(count[k]), float(t[order][k])

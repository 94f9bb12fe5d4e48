"""Route networks: waypoints, routes, capacity-constrained resources, aircraft performance.

A :class:`Network` is immutable and holds everything in a local metric frame
(x east, y north, metres). Files and the CLI speak latitude/longitude or metres
and knots; the conversion happens once, when the network is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from deconflict.errors import InputError
from deconflict.units import EARTH_RADIUS_M, KT_TO_MPS


@dataclass(frozen=True)
class Waypoint:
    """A named point of the network."""

    id: str
    """Unique name, e.g. ``"N_1"``."""
    x_m: float
    """East coordinate in the local frame [m]."""
    y_m: float
    """North coordinate in the local frame [m]."""
    lat: float | None = None
    """Latitude [deg] when the network was given in lat/lon, else ``None``."""
    lon: float | None = None
    """Longitude [deg] when the network was given in lat/lon, else ``None``."""


@dataclass(frozen=True)
class Route:
    """A polyline from an origin vertiport (first waypoint) to a destination (last)."""

    id: str
    """Unique route name, e.g. ``"U"``."""
    waypoint_ids: tuple[str, ...]
    """Waypoint names in flying order; first = origin, last = destination."""
    xy_m: np.ndarray = field(repr=False, compare=False)
    """Vertex coordinates, shape (k, 2) [m]."""

    @property
    def origin(self) -> str:
        """Origin vertiport (first waypoint)."""
        return self.waypoint_ids[0]

    @property
    def destination(self) -> str:
        """Destination vertiport (last waypoint)."""
        return self.waypoint_ids[-1]

    @cached_property
    def leg_lengths_m(self) -> np.ndarray:
        """Length of every leg, shape (k-1,) [m]."""
        return np.hypot(*np.diff(self.xy_m, axis=0).T)

    @cached_property
    def cumulative_m(self) -> np.ndarray:
        """Arc length at every vertex, shape (k,) [m]; starts at 0."""
        return np.concatenate([[0.0], np.cumsum(self.leg_lengths_m)])

    @property
    def length_m(self) -> float:
        """Total route length [m]."""
        return float(self.cumulative_m[-1])

    def arc_length_at(self, waypoint_id: str) -> float:
        """Arc length from the origin to ``waypoint_id`` [m] (first occurrence)."""
        return float(self.cumulative_m[self.waypoint_ids.index(waypoint_id)])


@dataclass(frozen=True)
class Resource:
    """A capacity-constrained point (merge or crossing) located at a waypoint."""

    id: str
    """Waypoint name the resource sits on."""
    capacity: int | None = None
    """Flights allowed per DCB window at this resource; ``None`` = the planner's default."""


@dataclass(frozen=True)
class AircraftPerformance:
    """Speed envelope shared by every aircraft of a scenario (SI)."""

    cruise_speeds_mps: tuple[float, ...]
    """Cruise speeds a flight's own speed is drawn from [m/s]."""
    min_speed_mps: float
    """Lowest speed a tactical advisory may command [m/s]."""
    max_speed_mps: float
    """Highest speed a tactical advisory may command [m/s]."""
    speed_step_mps: float
    """Speed change of one advisory step (Δv) [m/s]."""
    acceleration_mps2: float
    """Longitudinal acceleration limit, same for speeding up and slowing down [m/s²]."""

    def __post_init__(self) -> None:
        if not self.cruise_speeds_mps:
            raise InputError("aircraft.cruise_speeds_kt must list at least one speed")
        if not 0 < self.min_speed_mps <= self.max_speed_mps:
            raise InputError(
                "aircraft speeds must satisfy 0 < min_speed_kt <= max_speed_kt "
                f"(got {self.min_speed_mps / KT_TO_MPS:.1f} and "
                f"{self.max_speed_mps / KT_TO_MPS:.1f} kt)"
            )
        for v in self.cruise_speeds_mps:
            if not self.min_speed_mps <= v <= self.max_speed_mps:
                raise InputError(
                    f"cruise speed {v / KT_TO_MPS:.1f} kt lies outside "
                    f"[min_speed_kt, max_speed_kt] = [{self.min_speed_mps / KT_TO_MPS:.1f}, "
                    f"{self.max_speed_mps / KT_TO_MPS:.1f}] kt"
                )
        if self.speed_step_mps <= 0 or self.acceleration_mps2 <= 0:
            raise InputError("aircraft.speed_step_kt and aircraft.acceleration_mps2 must be > 0")


@dataclass(frozen=True)
class Network:
    """An immutable route network in a local metric frame."""

    name: str
    """Scenario name."""
    waypoints: dict[str, Waypoint]
    """Waypoints by name."""
    routes: tuple[Route, ...]
    """Routes in file order; flights refer to them by index or id."""
    resources: tuple[Resource, ...]
    """Capacity-constrained resources."""
    aircraft: AircraftPerformance
    """Aircraft performance shared by all flights."""
    description: str = ""
    """Free text shown by ``deconflict scenario show``."""
    origin_latlon: tuple[float, float] | None = None
    """(lat, lon) [deg] of the local frame's origin when built from lat/lon."""

    @cached_property
    def route_index(self) -> dict[str, int]:
        """Route id -> position in :attr:`routes`."""
        return {r.id: i for i, r in enumerate(self.routes)}

    @property
    def route_ids(self) -> tuple[str, ...]:
        """Route ids in order."""
        return tuple(r.id for r in self.routes)

    @property
    def resource_ids(self) -> tuple[str, ...]:
        """Resource ids in order."""
        return tuple(r.id for r in self.resources)

    @cached_property
    def origins(self) -> tuple[str, ...]:
        """Distinct origin vertiports, in route order."""
        return tuple(dict.fromkeys(r.origin for r in self.routes))

    @cached_property
    def route_origin_index(self) -> np.ndarray:
        """Index into :attr:`origins` of every route's origin, shape (n_routes,)."""
        return np.array([self.origins.index(r.origin) for r in self.routes], dtype=np.int64)

    def resource_offsets_m(self) -> np.ndarray:
        """Arc length from each route's origin to each resource, shape (n_routes, n_resources) [m].

        ``NaN`` where the route does not pass the resource.
        """
        out = np.full((len(self.routes), len(self.resources)), np.nan)
        for i, route in enumerate(self.routes):
            for j, res in enumerate(self.resources):
                if res.id in route.waypoint_ids:
                    out[i, j] = route.arc_length_at(res.id)
        return out

    @property
    def min_leg_length_m(self) -> float:
        """Shortest leg of any route [m]."""
        return float(min(r.leg_lengths_m.min() for r in self.routes))


def project_latlon(lat: np.ndarray, lon: np.ndarray, lat0: float, lon0: float) -> np.ndarray:
    """Project lat/lon [deg] to a local east/north frame around (lat0, lon0) [m].

    Equirectangular projection on a sphere of radius :data:`EARTH_RADIUS_M`,
    accurate to well under a metre over the few kilometres of a UAM corridor
    network. Returns shape (..., 2).
    """
    k = math.pi / 180.0
    x = EARTH_RADIUS_M * math.cos(lat0 * k) * (np.asarray(lon) - lon0) * k
    y = EARTH_RADIUS_M * (np.asarray(lat) - lat0) * k
    return np.stack([x, y], axis=-1)

"""A DCB instance as arrays: flights, their times to each constrained resource, capacities.

Windows are k = [kW, (k+1)W) for the estimated arrival time R_f + T_{f,p} of flight f
at resource p (SPEC §4). Every planner, the verifier and the plots count windows
with :func:`window_index`, so they can never disagree about where a flight is.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from deconflict.airspace.network import Network
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError
from deconflict.strategic.options import StrategicOptions
from deconflict.strategic.plan import separate_departures

NO_WINDOW_LIMIT = 1_000_000
"""Window capacity of a resource constrained by spacing alone (no window limit)."""
WINDOW_TOLERANCE = 1e-9
"""An arrival within this fraction of a window before a boundary counts in the later window
(0.2 µs at W = 200 s), so a release placed on a boundary by float arithmetic lands there."""

PAPER_ETA_S: dict[tuple[str, str], float] = {
    ("U", "N_1"): 225.0,
    ("D", "N_1"): 225.0,
    ("U", "N_2"): 300.0,
    ("D", "N_2"): 300.0,
    ("C", "N_2"): 150.0,
}
"""The authors' fixed times from departure to each resource of ``icm-paper-v1`` [s]."""


def window_index(arrival_s: np.ndarray | float, window_s: float) -> np.ndarray:
    """Window k = ⌊a / W⌋ of arrival times ``arrival_s`` [s] (see :data:`WINDOW_TOLERANCE`)."""
    return np.floor(np.asarray(arrival_s) / window_s + WINDOW_TOLERANCE).astype(np.int64)


@dataclass(frozen=True)
class DCBProblem:
    """One schedule's DCB instance, restricted to the capacity-constrained resources."""

    flight_id: np.ndarray
    """Flight names, shape (n,) [str]."""
    scheduled_s: np.ndarray
    """Scheduled departure S_f, shape (n,) [s]."""
    earliest_s: np.ndarray
    """Earliest release with departure separation alone, shape (n,) [s]."""
    origin: np.ndarray
    """Origin vertiport index per flight, shape (n,) [int]."""
    sequences: tuple[np.ndarray, ...]
    """Per origin, its flights in departure order (scheduled time, ties by schedule order)."""
    eta_s: np.ndarray
    """Estimated time from departure to each resource, shape (n, P) [s]; NaN = not on route."""
    resource_ids: tuple[str, ...]
    """The P constrained resources (waypoint names)."""
    capacity: np.ndarray
    """Flights allowed per window at each resource, shape (P,) [int]."""
    window_s: float
    """Window length W [s]."""
    separation_s: float
    """Departure separation Δ per origin [s]."""
    min_spacing_s: float = 0.0
    """Minimum time between consecutive passages at each resource [s]; 0 = none."""

    def __len__(self) -> int:
        return len(self.flight_id)

    @property
    def passes(self) -> np.ndarray:
        """Flight passes resource, shape (n, P) [bool]."""
        return ~np.isnan(self.eta_s)

    def windows(self, release_s: np.ndarray) -> np.ndarray:
        """Window index of every flight at every resource, shape (n, P); -1 = not on route."""
        arrival = np.where(self.passes, release_s[:, None] + np.nan_to_num(self.eta_s), 0.0)
        return np.where(self.passes, window_index(arrival, self.window_s), -1)

    def total_delay_s(self, release_s: np.ndarray) -> float:
        """Σ_f (R_f − S_f) [s]."""
        return float(np.sum(release_s - self.scheduled_s))


def resolve_capacities(
    network: Network, options: StrategicOptions
) -> tuple[tuple[str, ...], np.ndarray]:
    """The constrained resources and their capacities.

    Precedence: ``options.resource_capacity`` > the network file's capacity > ``options.capacity``.
    A resource left without any capacity is not constrained.

    Raises:
        InputError: a named resource that is not on any route, or no capacity anywhere.
    """
    on_routes = {w for r in network.routes for w in r.waypoint_ids}
    caps: dict[str, int] = {}
    for res in network.resources:
        cap = res.capacity if res.capacity is not None else options.capacity
        if cap is not None:
            caps[res.id] = cap
    if not caps and options.min_spacing_s and options.capacity is None:
        # spacing alone: every resource of the network, with no window limit
        caps = {res.id: NO_WINDOW_LIMIT for res in network.resources}
    for name, cap in (options.resource_capacity or {}).items():
        if name not in on_routes:
            raise InputError(
                f"resource '{name}' is not on any route of network '{network.name}' "
                f"(its resources: {', '.join(network.resource_ids) or 'none'})"
            )
        caps[name] = cap
    if not caps:
        raise InputError(
            "DCB needs a capacity: give --capacity C (flights per window at every resource) "
            "or per-resource capacities"
        )
    ids = tuple(caps)
    return ids, np.array([caps[i] for i in ids], dtype=np.int64)


def _geometry_eta(
    schedule: Schedule, network: Network, resource_ids: tuple[str, ...]
) -> np.ndarray:
    if schedule.cruise_speed_mps is None:
        raise InputError(
            "ETAs from geometry need every flight's cruise speed: add a cruise_speed_kt column "
            "to the demand file, draw speeds with a seed, or use --eta-mode paper"
        )
    offsets = np.full((len(network.routes), len(resource_ids)), np.nan)
    for i, route in enumerate(network.routes):
        for j, rid in enumerate(resource_ids):
            if rid in route.waypoint_ids:
                offsets[i, j] = route.arc_length_at(rid)
    return offsets[schedule.route] / schedule.cruise_speed_mps[:, None]


def _paper_eta(schedule: Schedule, network: Network, resource_ids: tuple[str, ...]) -> np.ndarray:
    table = np.full((len(network.routes), len(resource_ids)), np.nan)
    for i, route in enumerate(network.routes):
        for j, rid in enumerate(resource_ids):
            if rid not in route.waypoint_ids:
                continue
            if (route.id, rid) not in PAPER_ETA_S:
                raise InputError(
                    "ETA mode 'paper' holds the authors' fixed times for icm-paper-v1 only "
                    "(U, D to N_1 225 s and to N_2 300 s; C to N_2 150 s); network "
                    f"'{network.name}' has no preset time for route {route.id} at resource {rid}: "
                    "use --eta-mode geometry"
                )
            table[i, j] = PAPER_ETA_S[(route.id, rid)]
    return table[schedule.route]


ETA_MODELS: dict[str, Callable[[Schedule, Network, tuple[str, ...]], np.ndarray]] = {
    "geometry": _geometry_eta,
    "paper": _paper_eta,
}
"""ETA models by name: (schedule, network, resource ids) -> (n, P) times to resource [s]."""


def build_problem(schedule: Schedule, network: Network, options: StrategicOptions) -> DCBProblem:
    """The DCB instance of ``schedule`` on ``network`` under ``options``."""
    resource_ids, capacity = resolve_capacities(network, options)
    eta = ETA_MODELS[options.eta_mode](schedule, network, resource_ids)
    cap_for_rule = options.capacity if options.capacity is not None else int(capacity.min())
    delta = options.separation_for(cap_for_rule)
    origin = network.route_origin_index[schedule.route]
    sequences = []
    for o in np.unique(origin):
        idx = np.flatnonzero(origin == o)
        sequences.append(idx[np.argsort(schedule.scheduled_departure_s[idx], kind="stable")])
    earliest = separate_departures(schedule, network, delta).release_s
    return DCBProblem(
        flight_id=np.asarray(schedule.flight_id),
        scheduled_s=np.asarray(schedule.scheduled_departure_s, dtype=float),
        earliest_s=earliest,
        origin=origin,
        sequences=tuple(sequences),
        eta_s=eta,
        resource_ids=resource_ids,
        capacity=capacity,
        window_s=float(options.window_s),
        separation_s=float(delta),
        min_spacing_s=float(options.min_spacing_s or 0.0),
    )

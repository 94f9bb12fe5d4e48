"""Hand-built traffic states for the tactical tests."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from deconflict.airspace import Network
from deconflict.sim import RouteTable, TrafficState
from deconflict.sim.state import AIRBORNE, WAITING


def traffic(
    network: Network,
    routes: Sequence[str],
    s_m: Sequence[float],
    speed_mps: float = 33.0,
    airborne: Sequence[bool] | None = None,
) -> TrafficState:
    """One episode (batch 1) with aircraft at arc lengths ``s_m`` on ``routes``."""
    table = RouteTable.from_network(network)
    route = np.array([[network.route_index[r] for r in routes]])
    s = np.array([s_m], dtype=float)
    n = len(routes)
    air = np.ones((1, n), bool) if airborne is None else np.array([airborne])
    return TrafficState(
        exists=np.ones((1, n), bool),
        route=route,
        cruise_mps=np.full((1, n), speed_mps),
        scheduled_s=np.zeros((1, n)),
        release_s=np.zeros((1, n)),
        status=np.where(air, AIRBORNE, WAITING).astype(np.int8),
        s_m=s,
        speed_mps=np.full((1, n), speed_mps),
        target_mps=np.full((1, n), speed_mps),
        xy_m=table.position(route, s),
        depart_s=np.zeros((1, n)),
        arrive_s=np.full((1, n), np.nan),
        alerts=np.zeros((1, n), dtype=np.int64),
        commands=np.zeros((1, n), dtype=np.int64),
        collide_s=np.full((1, n), np.nan),
        mark_s=np.full((1, n), np.nan),
    )


def at(network: Network, route: str, waypoint: str, offset_m: float) -> float:
    """Arc length on ``route`` ``offset_m`` past (negative: before) ``waypoint`` [m]."""
    return network.routes[network.route_index[route]].arc_length_at(waypoint) + offset_m

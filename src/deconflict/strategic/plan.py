"""Delay plans and plain departure separation (the strategic layer's simplest planner)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from deconflict.airspace.network import Network
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError
from deconflict.strategic.options import NO_DCB_SEPARATION_S

__all__ = ["NO_DCB_SEPARATION_S", "DelayPlan", "separate_departures"]


@dataclass(frozen=True)
class DelayPlan:
    """Release times for every flight of one schedule, handed to the simulator in memory."""

    release_s: np.ndarray
    """Release (required departure) time R_f per flight, schedule order, shape (n,) [s]."""
    method: str
    """Name of the planner that made the plan."""
    info: dict[str, float | str] = field(default_factory=dict)
    """Planner diagnostics: ``solve_time_s``, ``gap``, ``status``, ... (see each planner)."""


def separate_departures(
    schedule: Schedule, network: Network, separation_s: float = NO_DCB_SEPARATION_S
) -> DelayPlan:
    """Release each flight at the earliest time ≥ S_f keeping Δ to the previous one at its origin.

    Flights leave each origin vertiport in scheduled order (ties by array order).
    R_k = max(S_k, R_{k-1} + Δ), computed in closed form as
    R_k = kΔ + max_{j≤k}(S_j − jΔ) per origin.
    """
    if not np.isfinite(separation_s) or separation_s < 0:
        raise InputError(f"departure separation must be >= 0 s (got {separation_s})")
    release = np.empty(len(schedule))
    origin = network.route_origin_index[schedule.route]
    for o in np.unique(origin):
        idx = np.flatnonzero(origin == o)
        idx = idx[np.argsort(schedule.scheduled_departure_s[idx], kind="stable")]
        k = np.arange(len(idx)) * separation_s
        release[idx] = k + np.maximum.accumulate(schedule.scheduled_departure_s[idx] - k)
    return DelayPlan(release, "separation", {"separation_s": float(separation_s)})

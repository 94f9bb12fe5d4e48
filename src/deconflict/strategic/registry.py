"""Strategic planners by name, and the options they share.

Every planner is a callable ``(schedule, network) -> DelayPlan``; the runner
and the CLI ask :func:`make_planner` for one by name and never look inside.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from deconflict.airspace.network import Network
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError
from deconflict.strategic.plan import NO_DCB_SEPARATION_S, DelayPlan, separate_departures

Planner = Callable[[Schedule, Network], DelayPlan]
"""Turns one schedule into release times."""


@dataclass(frozen=True)
class StrategicOptions:
    """Options shared by the strategic planners (SPEC §4)."""

    capacity: int | None = None
    """Flights per window at every resource without its own capacity; None = no DCB limit."""
    window_s: float = 200.0
    """DCB window length W [s]."""
    separation_s: float | None = None
    """Departure separation Δ [s]; None = max(⌊W / C⌋, 20) with DCB, 20 without."""
    eta_mode: str = "geometry"
    """Estimated time to each resource: ``geometry`` (route length / cruise) or ``paper`` preset."""
    time_limit_s: float | None = None
    """MILP wall-clock limit [s]; None = solve to proven optimality."""

    def __post_init__(self) -> None:
        if self.capacity is not None and self.capacity < 1:
            raise InputError(f"capacity must be >= 1 flight per window (got {self.capacity})")
        if not self.window_s > 0:
            raise InputError(f"window must be > 0 s (got {self.window_s})")
        if self.separation_s is not None and self.separation_s < 0:
            raise InputError(f"departure separation must be >= 0 s (got {self.separation_s})")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise InputError(f"time limit must be > 0 s (got {self.time_limit_s})")

    @property
    def resolved_separation_s(self) -> float:
        """Δ actually used: the explicit value, else the authors' rule."""
        if self.separation_s is not None:
            return self.separation_s
        if self.capacity is None:
            return NO_DCB_SEPARATION_S
        return max(float(self.window_s // self.capacity), NO_DCB_SEPARATION_S)


def _separation(options: StrategicOptions) -> Planner:
    delta = options.separation_s if options.separation_s is not None else NO_DCB_SEPARATION_S

    def plan(schedule: Schedule, network: Network) -> DelayPlan:
        return separate_departures(schedule, network, delta)

    return plan


PLANNERS: dict[str, Callable[[StrategicOptions], Planner]] = {"separation": _separation}
"""Planner factories by method name."""


def make_planner(method: str, options: StrategicOptions | None = None) -> Planner:
    """The planner called ``method`` configured with ``options``."""
    if method not in PLANNERS:
        raise InputError(
            f"unknown strategic method '{method}': use one of {', '.join(sorted(PLANNERS))}"
        )
    return PLANNERS[method](options or StrategicOptions())

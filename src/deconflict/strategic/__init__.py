"""Strategic conflict management: departure separation and demand-capacity balancing."""

from deconflict.strategic.plan import NO_DCB_SEPARATION_S, DelayPlan, separate_departures
from deconflict.strategic.registry import PLANNERS, Planner, StrategicOptions, make_planner

__all__ = [
    "NO_DCB_SEPARATION_S",
    "PLANNERS",
    "DelayPlan",
    "Planner",
    "StrategicOptions",
    "make_planner",
    "separate_departures",
]

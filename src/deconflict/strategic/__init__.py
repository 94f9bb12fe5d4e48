"""Strategic conflict management: departure separation and demand-capacity balancing."""

from deconflict.strategic.heuristic import DCBBook, heuristic_releases
from deconflict.strategic.options import ETA_MODES, NO_DCB_SEPARATION_S, StrategicOptions
from deconflict.strategic.plan import DelayPlan, separate_departures
from deconflict.strategic.problem import DCBProblem, build_problem, window_index
from deconflict.strategic.registry import PLANNERS, Planner, make_planner
from deconflict.strategic.verify import PlanError, occupancy, verify_plan

__all__ = [
    "ETA_MODES",
    "NO_DCB_SEPARATION_S",
    "PLANNERS",
    "DCBBook",
    "DCBProblem",
    "DelayPlan",
    "PlanError",
    "Planner",
    "StrategicOptions",
    "build_problem",
    "heuristic_releases",
    "make_planner",
    "occupancy",
    "separate_departures",
    "verify_plan",
    "window_index",
]

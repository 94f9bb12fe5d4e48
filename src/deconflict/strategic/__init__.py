"""Strategic conflict management: departure separation and demand-capacity balancing."""

from deconflict._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "DCBBook": "heuristic",
        "heuristic_releases": "heuristic",
        "ETA_MODES": "options",
        "NO_DCB_SEPARATION_S": "options",
        "StrategicOptions": "options",
        "DelayPlan": "plan",
        "separate_departures": "plan",
        "DCBProblem": "problem",
        "build_problem": "problem",
        "window_index": "problem",
        "PLANNERS": "registry",
        "Planner": "registry",
        "make_planner": "registry",
        "PlanError": "verify",
        "occupancy": "verify",
        "verify_plan": "verify",
    },
)

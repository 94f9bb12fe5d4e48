"""Strategic planners by name, and the options they share.

Every planner is a callable ``(schedule, network) -> DelayPlan``; the runner
and the CLI ask :func:`make_planner` for one by name and never look inside.
Every DCB plan passes :func:`~deconflict.strategic.verify.verify_plan` before it
is returned.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from deconflict.airspace.network import Network
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError
from deconflict.strategic.options import NO_DCB_SEPARATION_S, StrategicOptions
from deconflict.strategic.plan import DelayPlan, separate_departures
from deconflict.strategic.problem import DCBProblem, build_problem
from deconflict.strategic.verify import verify_plan

__all__ = ["PLANNERS", "Planner", "StrategicOptions", "make_planner"]

Planner = Callable[[Schedule, Network], DelayPlan]
"""Turns one schedule into release times."""

Solver = Callable[[DCBProblem], tuple[np.ndarray, dict[str, float | str]]]


def _separation(options: StrategicOptions) -> Planner:
    delta = options.separation_s if options.separation_s is not None else NO_DCB_SEPARATION_S

    def plan(schedule: Schedule, network: Network) -> DelayPlan:
        return separate_departures(schedule, network, delta)

    return plan


def _dcb(method: str, options: StrategicOptions, solve: Solver) -> Planner:
    """A DCB planner: build the instance, solve it, verify the plan, hand it on."""

    def plan(schedule: Schedule, network: Network) -> DelayPlan:
        problem = build_problem(schedule, network, options)
        release, info = solve(problem)
        verify_plan(problem, release, method)
        info = {**info, "separation_s": problem.separation_s}
        return DelayPlan(np.asarray(release, dtype=float), method, info)

    return plan


# The solvers are imported when a plan is made: HiGHS and scipy.sparse are not needed to fly
# the paper's traffic without DCB, and cost a tenth of a second at start-up (issue 14).


def _milp(options: StrategicOptions) -> Planner:
    def solve(problem: DCBProblem) -> tuple[np.ndarray, dict[str, float | str]]:
        from deconflict.strategic.milp import solve_milp

        return solve_milp(problem, options)

    return _dcb("milp", options, solve)


def _heuristic(options: StrategicOptions) -> Planner:
    def solve(problem: DCBProblem) -> tuple[np.ndarray, dict[str, float | str]]:
        from deconflict.strategic.heuristic import solve_heuristic

        return solve_heuristic(problem)

    return _dcb("heuristic", options, solve)


PLANNERS: dict[str, Callable[[StrategicOptions], Planner]] = {
    "separation": _separation,
    "milp": _milp,
    "heuristic": _heuristic,
}
"""Planner factories by method name."""


def make_planner(method: str, options: StrategicOptions | None = None) -> Planner:
    """The planner called ``method`` configured with ``options``."""
    if method not in PLANNERS:
        raise InputError(
            f"unknown strategic method '{method}': use one of {', '.join(sorted(PLANNERS))}"
        )
    return PLANNERS[method](options or StrategicOptions())

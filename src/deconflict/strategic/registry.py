"""Strategic planners by name, and the options they share.

Every planner is a callable ``(schedule, network) -> DelayPlan``; the runner
and the CLI ask :func:`make_planner` for one by name and never look inside.
Every DCB plan passes :func:`~deconflict.strategic.verify.verify_plan` before it
is returned, and every conflict-free plan
:func:`~deconflict.strategic.conflictfree.verify_conflict_free`.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from deconflict.airspace.network import Network
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError
from deconflict.strategic.options import (
    CONFLICT_FREE_TIME_LIMIT_S,
    NO_DCB_SEPARATION_S,
    StrategicOptions,
)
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


def _conflict_free(method: str, options: StrategicOptions) -> Planner:
    """A conflict-free planner (:mod:`.conflictfree`): optimal or first come, first served;
    robust (every forbidden offset widened by an ETA model's buffers) with ``eta_model``."""
    from pathlib import Path

    distance = options.resolved_min_distance_m
    model = None
    if options.eta_model is not None:
        from deconflict.strategic.eta_model import EtaModel

        model = EtaModel.load(Path(options.eta_model))
        buffer = model.pair_buffers(options.resolved_robust_quantile)

    def plan(schedule: Schedule, network: Network) -> DelayPlan:
        from deconflict.strategic.conflictfree import (
            first_come_releases,
            solve_conflict_free_milp,
            verify_buffered,
            verify_conflict_free,
        )
        from deconflict.strategic.pairs import Trajectories

        robust = None
        if model is not None:
            model.check_matches(str(options.eta_model), network)
            robust = buffer
        traj = Trajectories.of(schedule, network)
        if method == "conflict-free":
            limit = options.time_limit_s or CONFLICT_FREE_TIME_LIMIT_S
            release, info = solve_conflict_free_milp(
                traj, distance, time_limit_s=limit, mip_gap=options.mip_gap, buffer=robust
            )
        else:
            t0 = time.perf_counter()
            release = first_come_releases(traj, distance, buffer=robust)
            info = {"solve_time_s": time.perf_counter() - t0}
        pairs = verify_conflict_free(traj, release, distance)
        info = {**info, "min_distance_m": distance, "pairs_checked": float(pairs)}
        if robust is not None:
            verify_buffered(traj, release, distance, robust)
            info = {**info, "robust_quantile": robust.q, "max_buffer_s": robust.max_s}
        return DelayPlan(release, method, info)

    return plan


PLANNERS: dict[str, Callable[[StrategicOptions], Planner]] = {
    "separation": _separation,
    "milp": _milp,
    "heuristic": _heuristic,
    "conflict-free": lambda options: _conflict_free("conflict-free", options),
    "conflict-free-online": lambda options: _conflict_free("conflict-free-online", options),
}
"""Planner factories by method name."""


def make_planner(method: str, options: StrategicOptions | None = None) -> Planner:
    """The planner called ``method`` configured with ``options``."""
    if method not in PLANNERS:
        raise InputError(
            f"unknown strategic method '{method}': use one of {', '.join(sorted(PLANNERS))}"
        )
    return PLANNERS[method](options or StrategicOptions())

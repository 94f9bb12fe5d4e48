"""Optimal DCB: exact optimum against exhaustive search, known cases, time limits, big models."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from deconflict.strategic import (
    StrategicOptions,
    heuristic_releases,
    make_planner,
    separate_departures,
    verify_plan,
)
from deconflict.strategic.bounds import single_resource_lower_bound
from deconflict.strategic.milp import solve_milp
from tests.strategic.helpers import NET, brute_force_optimum, problem, schedule

SPEEDS = [64.0, 66.0, 68.0, 70.0]


@st.composite
def small_instances(draw, max_flights: int = 5):
    n = draw(st.integers(2, max_flights))
    routes = draw(st.lists(st.sampled_from(["U", "D", "C"]), min_size=n, max_size=n))
    times = draw(st.lists(st.integers(0, 3000).map(lambda t: t / 10), min_size=n, max_size=n))
    speeds = draw(st.lists(st.sampled_from(SPEEDS), min_size=n, max_size=n))
    capacity = draw(st.integers(1, 3))
    window = draw(st.sampled_from([100.0, 200.0]))
    return routes, times, speeds, {"capacity": capacity, "window_s": window}


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_instances())
def test_milp_optimum_equals_exhaustive_search(instance):
    routes, times, speeds, options = instance
    p = problem(routes, times, speeds, **options)
    release, info = solve_milp(p, StrategicOptions(**options))
    verify_plan(p, release, "milp")
    assert info["status"] == "optimal" and info["gap"] == 0.0
    assert p.total_delay_s(release) == pytest.approx(brute_force_optimum(p), abs=1e-6)


def test_capacity_at_least_the_flights_gives_only_separation_delays():
    routes, times = ["U", "D", "C", "U", "C"], [0.0, 1.0, 2.0, 3.0, 4.0]
    plan = make_planner("milp", StrategicOptions(capacity=5))(schedule(routes, times), NET)
    expected = separate_departures(schedule(routes, times), NET, 40.0).release_s  # ⌊200/5⌋
    np.testing.assert_allclose(plan.release_s, expected)
    assert plan.info["status"] == "optimal"


def test_capacity_one_gives_one_flight_per_window():
    rng = np.random.default_rng(11)
    routes = list(rng.choice(["U", "D", "C"], size=9))
    times = list(np.round(rng.uniform(0, 200, size=9), 1))
    p = problem(routes, times, capacity=1)
    release, info = solve_milp(p, StrategicOptions(capacity=1))
    assert info["status"] == "optimal"
    windows = p.windows(release)
    for j in range(2):
        k = windows[p.passes[:, j], j]
        assert np.unique(k).size == k.size


def _thirty(seed: int, capacity: int):
    from deconflict.demand import generate_schedule

    sched = generate_schedule(NET, np.random.default_rng(seed), interval_s=30.0)
    return sched, StrategicOptions(capacity=capacity)


@pytest.mark.parametrize("capacity", [2, 4, 7])
def test_paper_size_tables_are_solved_to_proven_optimality(capacity):
    sched, options = _thirty(5, capacity)
    plan = make_planner("milp", options)(sched, NET)
    heuristic = make_planner("heuristic", options)(sched, NET)
    assert plan.info["status"] == "optimal" and plan.info["gap"] == 0.0
    assert plan.info["lower_bound_s"] == pytest.approx(plan.info["objective_s"])
    total = float(np.sum(plan.release_s - sched.scheduled_departure_s))
    assert total == pytest.approx(plan.info["objective_s"])
    assert total <= float(np.sum(heuristic.release_s - sched.scheduled_departure_s)) + 1e-6


def test_a_time_limit_returns_a_verified_plan_with_its_gap():
    from deconflict.demand import generate_schedule

    sched = generate_schedule(NET, np.random.default_rng(2), interval_s=30.0, flights_per_route=30)
    options = StrategicOptions(capacity=4, time_limit_s=0.5)
    plan = make_planner("milp", options)(sched, NET)  # verified inside, or it raises
    info = plan.info
    assert info["status"] in {"optimal", "time_limit", "not_proven"}
    assert 0.0 <= float(info["gap"]) < 0.05
    assert float(info["lower_bound_s"]) <= float(info["objective_s"]) <= float(info["heuristic_s"])


def test_a_model_too_large_to_prove_still_gives_a_plan_and_an_honest_gap():
    sched, _ = _thirty(1, 4)
    options = StrategicOptions(capacity=4, milp_max_binaries=400)
    plan = make_planner("milp", options)(sched, NET)
    exact = make_planner("milp", StrategicOptions(capacity=4))(sched, NET)
    lower, total = float(plan.info["lower_bound_s"]), float(plan.info["objective_s"])
    assert lower <= float(exact.info["objective_s"]) + 1e-6 <= total + 2e-6
    assert float(plan.info["gap"]) == pytest.approx((total - lower) / total, abs=1e-12)


def test_lower_bounds_never_exceed_the_optimum():
    sched, options = _thirty(3, 5)
    p = problem(
        [NET.routes[int(r)].id for r in sched.route],
        list(sched.scheduled_departure_s),
        list(sched.cruise_speed_mps / 0.514444),
        capacity=5,
    )
    release, info = solve_milp(p, options)
    assert single_resource_lower_bound(p) <= p.total_delay_s(release) + 1e-6
    assert p.total_delay_s(heuristic_releases(p)) >= p.total_delay_s(release) - 1e-6


def test_no_flight_at_a_constrained_resource_means_separation_only():
    p = problem(["C", "C"], [0.0, 3.0], resource_capacity={"N_1": 1})
    release, info = solve_milp(p, StrategicOptions(resource_capacity={"N_1": 1}))
    np.testing.assert_allclose(release, p.earliest_s)
    assert info["status"] == "optimal"

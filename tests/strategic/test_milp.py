"""Optimal DCB: exact optimum against exhaustive search, known cases, time limits, big models."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from deconflict.strategic import (
    DCBProblem,
    StrategicOptions,
    heuristic_releases,
    make_planner,
    separate_departures,
    verify_plan,
)
from deconflict.strategic.bounds import single_resource_lower_bound
from deconflict.strategic.milp import solve_milp
from deconflict.strategic.problem import window_index
from deconflict.strategic.ranges import consistent_ranges
from deconflict.strategic.timeindexed import candidate_releases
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


def _boundary_chain_instance() -> tuple[DCBProblem, float]:
    """62 flights, one resource X (capacity 1, W = 200 s, Δ = 700 s), where a flight A the
    heuristic holds to the start of window 18 at X is followed at its origin by B, Δ later
    and past 4096 s: there R_A + Δ rounds down, so R_B − Δ lies an ulp below R_A (the
    window-18 start). Release order: 58 unconstrained flights, Y, A | Z, B; so the first
    stretch of 60 free flights ends at A and holds Z (window 17 at X) and B at their
    releases. Returns the instance and A's release in the heuristic plan [s]."""
    w, delta, eta_a = 200.0, 700.0, 117.0 + 32 / 997
    # name, origin, scheduled [s], earliest [s], time to X [s] (NaN: not on X)
    flights = [(f"U{i}", 2 + i, 100.0 + i, 100.0 + i, math.nan) for i in range(58)]
    flights += [
        ("Y", 1, 2790.0, 2790.0, math.nan),
        ("Z", 1, 2791.0, 2790.0 + delta, 10.0),  # behind Y, passes X at 3500 s
        ("A", 0, 3300.0, 3300.0, eta_a),  # window 17 full with Z: held to 3600 − T_A
        ("B", 0, 3301.0, 3300.0 + delta, math.nan),
    ]
    origin = np.array([f[1] for f in flights])
    scheduled = np.array([f[2] for f in flights])
    p = DCBProblem(
        flight_id=np.array([f[0] for f in flights], dtype=object),
        scheduled_s=scheduled,
        earliest_s=np.array([f[3] for f in flights]),
        origin=origin,
        sequences=tuple(
            np.flatnonzero(origin == o)[np.argsort(scheduled[origin == o], kind="stable")]
            for o in np.unique(origin)
        ),
        eta_s=np.array([[f[4]] for f in flights]),
        resource_ids=("X",),
        capacity=np.array([1]),
        window_s=w,
        separation_s=delta,
    )
    return p, 18 * w - eta_a


def test_a_release_on_a_window_start_an_ulp_past_its_successors_range_is_kept():
    # The optimal solve used to fail with "a constant row of the DCB model is violated" (the
    # DFW city day at C = 4): the chain R_A ≤ R_B − Δ cut A's range an ulp below its window
    # start, where window_index still counts window 18 but the candidates stopped at 17.
    p, r_a = _boundary_chain_instance()
    a = int(np.flatnonzero(p.flight_id == "A")[0])
    heuristic = heuristic_releases(p)
    assert heuristic[a] == r_a and (r_a + p.separation_s) - p.separation_s < r_a
    release, info = solve_milp(p, StrategicOptions(capacity=1))
    verify_plan(p, release, "milp")
    # Z waits a window (100 s more) and A, B go at their earliest: 1498 s less 0 s for A
    assert info["status"] == "optimal" and info["gap"] == 0.0
    assert p.total_delay_s(release) == pytest.approx(1498.0, abs=1e-6)
    assert p.total_delay_s(release) < p.total_delay_s(heuristic)


def test_every_window_a_range_reaches_has_a_candidate():
    # A range that ends an ulp before a window start at X still reaches that window by
    # window_index's tolerance, so the candidates must too (they stopped a window short).
    p, r_a = _boundary_chain_instance()
    a = int(np.flatnonzero(p.flight_id == "A")[0])
    lo, hi = p.earliest_s, p.earliest_s + 2000.0
    hi[a] = np.nextafter(r_a, -math.inf)
    ranges = consistent_ranges(p, lo, hi, proven=False)
    cands = candidate_releases(p, ranges)[a]
    assert cands.min() >= lo[a] and cands.max() <= hi[a]
    reached = np.arange(ranges.lo[a, 0], ranges.hi[a, 0] + 1)
    windows = window_index(cands + p.eta_s[a, 0], p.window_s)
    np.testing.assert_array_equal(np.unique(windows), reached)

"""Minimum time spacing at resources: the heuristic keeps it, the verifier catches a breach, and
the options refuse what cannot be planned."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deconflict.errors import InputError
from deconflict.strategic import PlanError, make_planner, verify_plan, window_index
from deconflict.strategic.bounds import single_resource_lower_bound
from deconflict.strategic.heuristic import heuristic_releases
from deconflict.strategic.milp import solve_milp
from deconflict.strategic.options import StrategicOptions
from deconflict.strategic.ranges import proven_ranges
from deconflict.strategic.timeindexed import MERGE_S, candidate_releases
from tests.strategic.helpers import NET, problem, schedule


def passage_gaps(p, release):
    gaps = []
    for j in range(len(p.resource_ids)):
        on = np.flatnonzero(p.passes[:, j])
        gaps.append(np.diff(np.sort(release[on] + p.eta_s[on, j])))
    return gaps


def flight_lists(horizon_s: float, most: int) -> st.SearchStrategy:
    """(route, scheduled departure) lists for the property tests."""
    return st.lists(
        st.tuples(st.sampled_from(["U", "D", "C"]), st.floats(0, horizon_s)),
        min_size=2,
        max_size=most,
    )


@settings(max_examples=60, deadline=None, derandomize=True)
@given(flight_lists(600, 25), st.sampled_from([None, 2, 4]), st.floats(5.0, 60.0))
def test_heuristic_plans_never_break_the_spacing(flights, capacity, spacing):
    routes, departures = zip(*flights, strict=True)
    p = problem(list(routes), list(departures), capacity=capacity, min_spacing_s=spacing)
    release = heuristic_releases(p)
    verify_plan(p, release, "heuristic")  # capacity, Δ, R >= S and spacing
    for gap in passage_gaps(p, release):
        assert np.all(gap >= spacing - 1e-6)
    assert np.all(release >= p.scheduled_s)


def test_spacing_alone_constrains_every_resource_and_the_verifier_catches_a_breach():
    p = problem(["U", "D", "C"], [0.0, 0.0, 75.0], min_spacing_s=30.0)
    assert set(p.resource_ids) == {r.id for r in NET.resources}
    release = heuristic_releases(p)
    assert all(np.all(g >= 30.0 - 1e-9) for g in passage_gaps(p, release))
    assert release.max() > 0  # the merge forced a delay
    with pytest.raises(PlanError, match=r"pass N_\d .* apart \(spacing 30 s\)"):
        verify_plan(p, p.scheduled_s.copy(), "test")


def test_spacing_options_are_checked():
    with pytest.raises(InputError, match=r"min_spacing_s \(--min-spacing\) must be in \(0, "):
        StrategicOptions(min_spacing_s=0.0)
    plan = make_planner("heuristic", StrategicOptions(min_spacing_s=10.0))(
        schedule(["U", "D"], [0.0, 0.0]), NET
    )
    assert plan.info["separation_s"] == 20.0  # Δ as without DCB


def random_instance(seed, max_flights=12, horizon_s=300.0):
    """Flights on U, D, C within ``horizon_s``, a capacity (or none) and a spacing."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, max_flights + 1))
    routes = list(rng.choice(["U", "D", "C"], size=n))
    departures = list(np.round(rng.uniform(0, horizon_s, size=n), 1))
    speeds = list(rng.uniform(60.0, 80.0, size=n))
    capacity = [None, 2, 3, 5][int(rng.integers(4))]
    spacing = float(rng.choice([8.0, 11.0, 20.0, 35.0]))
    return problem(routes, departures, speeds, capacity=capacity, min_spacing_s=spacing)


@pytest.mark.parametrize("seed", range(15))
def test_milp_with_spacing_is_never_worse_than_the_heuristic_and_keeps_it(seed):
    p = random_instance(seed, max_flights=9)
    # a time limit keeps the test short; the plan is still the best found, never worse
    options = StrategicOptions(min_spacing_s=p.min_spacing_s, time_limit_s=3.0)
    release, info = solve_milp(p, options)
    heuristic = heuristic_releases(p)
    verify_plan(p, release, "milp")  # capacity, Δ, R >= S and spacing
    verify_plan(p, heuristic, "heuristic")
    for gap in passage_gaps(p, release):
        assert np.all(gap >= p.min_spacing_s - 1e-6)
    assert p.total_delay_s(release) <= p.total_delay_s(heuristic) + 1e-6
    # the bounds ignore the release grid: they hold for the continuous problem
    assert info["continuous_lower_bound_s"] <= p.total_delay_s(release) + 1e-6
    assert single_resource_lower_bound(p) <= p.total_delay_s(release) + 1e-6
    assert info["grid_s"] == 1.0


def grid_optimum(p, cands):
    """Least total delay over every combination of the candidate releases ``cands`` that keeps
    Δ, capacity and the spacing (passages closer than s − MERGE_S conflict, as in the model),
    by depth-first search cut where the delay already exceeds the best [s]."""
    order = [int(f) for seq in p.sequences for f in seq]
    first_of_origin = {int(seq[0]) for seq in p.sequences}
    counts: dict[tuple[int, int], int] = {}
    placed: list[tuple[int, float]] = []
    best = [math.inf]
    floor = [float(cands[f][0] - p.scheduled_s[f]) for f in order]

    def clash(f, r):
        for g, rg in placed:
            for j in np.flatnonzero(p.passes[f] & p.passes[g]):
                gap = abs(r + p.eta_s[f, j] - rg - p.eta_s[g, j])
                if gap < p.min_spacing_s - MERGE_S:
                    return True
        return False

    def place(i, prev, cost):
        if cost + sum(floor[i:]) >= best[0] - 1e-9:
            return
        if i == len(order):
            best[0] = cost
            return
        f = order[i]
        for r in cands[f]:
            if f not in first_of_origin and r < prev + p.separation_s - MERGE_S:
                continue
            keys = [
                (int(j), int(window_index(r + p.eta_s[f, j], p.window_s)))
                for j in np.flatnonzero(p.passes[f])
            ]
            if any(counts.get(k, 0) >= p.capacity[k[0]] for k in keys) or clash(f, r):
                continue
            for k in keys:
                counts[k] = counts.get(k, 0) + 1
            placed.append((f, float(r)))
            place(i + 1, float(r), cost + float(r) - float(p.scheduled_s[f]))
            placed.pop()
            for k in keys:
                counts[k] -= 1

    place(0, -math.inf, 0.0)
    return best[0]


@pytest.mark.parametrize("seed", range(12))
def test_milp_with_spacing_is_the_optimum_over_its_own_release_grid(seed):
    p = random_instance(1000 + seed, max_flights=5, horizon_s=120.0)
    release, info = solve_milp(p, StrategicOptions(min_spacing_s=p.min_spacing_s))
    assert info["status"] == "optimal"
    heuristic = heuristic_releases(p)
    cands = candidate_releases(p, proven_ranges(p, heuristic), anchors=(heuristic, release))
    assert cands is not None
    assert p.total_delay_s(release) == pytest.approx(grid_optimum(p, cands), abs=1e-6)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(flight_lists(300, 10), st.sampled_from([None, 2, 4]), st.floats(5.0, 40.0))
def test_milp_plans_never_break_the_spacing(flights, capacity, spacing):
    # the planner verifies every plan (capacity, Δ, R >= S, spacing) before returning it
    routes, departures = zip(*flights, strict=True)
    p = problem(list(routes), list(departures), capacity=capacity, min_spacing_s=spacing)
    plan = make_planner("milp", StrategicOptions(capacity=capacity, min_spacing_s=spacing))(
        schedule(list(routes), list(departures)), NET
    )
    for gap in passage_gaps(p, plan.release_s):
        assert np.all(gap >= spacing - 1e-6)
    assert np.all(plan.release_s >= p.scheduled_s - 1e-9)

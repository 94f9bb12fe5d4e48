"""Properties over random instances: capacity, R ≥ S and Δ always hold; MILP ≤ heuristic."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from deconflict.strategic import StrategicOptions, make_planner
from deconflict.strategic.problem import build_problem
from tests.strategic.helpers import NET, schedule

SPEEDS = [64.0, 66.0, 68.0, 70.0]


@st.composite
def instances(draw):
    n = draw(st.integers(1, 12))
    routes = draw(st.lists(st.sampled_from(["U", "D", "C"]), min_size=n, max_size=n))
    times = draw(st.lists(st.integers(0, 6000).map(lambda t: t / 10), min_size=n, max_size=n))
    speeds = draw(st.lists(st.sampled_from(SPEEDS), min_size=n, max_size=n))
    per_resource = draw(st.sampled_from([None, {"N_1": 1}, {"N_2": 2}, {"N_1": 3, "N_2": 1}]))
    options = StrategicOptions(
        capacity=draw(st.integers(1, 5)),
        window_s=draw(st.sampled_from([60.0, 200.0, 450.0])),
        separation_s=draw(st.sampled_from([None, 0.0, 35.0])),
        eta_mode=draw(st.sampled_from(["geometry", "paper"])),
        resource_capacity=per_resource,
    )
    return schedule(routes, times, speeds), options


def _check(sched, options, release):
    """The DCB rules, checked here without the planner's own verifier."""
    p = build_problem(sched, NET, options)
    assert np.all(release >= sched.scheduled_departure_s - 1e-9)
    origin = NET.route_origin_index[sched.route]
    for o in np.unique(origin):
        r = np.sort(release[origin == o])
        assert np.all(np.diff(r) >= p.separation_s - 1e-6)
    for j, cap in enumerate(p.capacity):
        on = p.passes[:, j]
        k = np.floor((release[on] + p.eta_s[on, j]) / p.window_s + 1e-9).astype(int)
        assert np.bincount(k).max(initial=0) <= cap


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_every_plan_keeps_capacity_schedule_and_separation(instance):
    sched, options = instance
    milp = make_planner("milp", options)(sched, NET)
    heuristic = make_planner("heuristic", options)(sched, NET)
    _check(sched, options, milp.release_s)
    _check(sched, options, heuristic.release_s)
    s = sched.scheduled_departure_s
    assert np.sum(heuristic.release_s - s) >= np.sum(milp.release_s - s) - 1e-6
    assert milp.info["status"] == "optimal"

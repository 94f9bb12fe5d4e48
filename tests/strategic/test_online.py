"""Online heuristic DCB inside the real simulator: unscheduled flights admitted on request."""

from __future__ import annotations

import numpy as np

from deconflict.sim import Episode, SimConfig, Simulator
from deconflict.strategic import StrategicOptions, make_planner, verify_plan
from deconflict.strategic.online import OnlineDCBHook, online_hook_factory
from deconflict.strategic.problem import build_problem
from tests.strategic.helpers import NET, schedule

OPTIONS = StrategicOptions(capacity=1)


def _run(episodes, hook):
    return Simulator(NET, SimConfig()).run(episodes, [hook])


def test_unplanned_flights_are_released_by_the_hook_one_per_window():
    sched = schedule(["U", "D", "C", "C"], [10.0, 12.0, 14.0, 16.0])
    episode = Episode(sched, np.full(len(sched), np.inf))  # nobody planned: all request online
    hook = OnlineDCBHook([episode], NET, OPTIONS)
    result = _run([episode], hook)
    state = result.state
    assert np.all(np.isfinite(state.depart_s[0])) and np.all(np.isfinite(state.arrive_s[0]))
    release = state.release_s[0]
    np.testing.assert_allclose(release, hook.books[0].release_s)
    hook.verify()
    verify_plan(build_problem(sched, NET, OPTIONS), release, "online")
    # Requests are seen at the first decision instant after S (every 5 s) and never beaten.
    first_decision = np.ceil(sched.scheduled_departure_s / 5.0) * 5.0
    assert np.all(release >= first_decision - 1e-9)
    np.testing.assert_allclose(state.depart_s[0], release, atol=1e-9)
    windows = build_problem(sched, NET, OPTIONS).windows(release)
    assert np.unique(windows[:, 1]).size == len(sched)  # all four share N_2: one per window


def test_an_inserted_flight_fits_around_the_planned_flow():
    sched = schedule(["U", "D", "C", "U"], [0.0, 30.0, 60.0, 40.0])
    planned = make_planner("heuristic", OPTIONS)(schedule(["U", "D", "C"], [0.0, 30.0, 60.0]), NET)
    release = np.full(len(sched), np.inf)
    names = list(sched.flight_id)
    planned_names = ["F0", "F1", "F2"]
    for k, name in enumerate(planned_names):  # the plan was made without the fourth flight
        release[names.index(name)] = planned.release_s[k]
    episode = Episode(sched, release)
    factory = online_hook_factory(NET, OPTIONS)
    hooks = factory([episode], [np.random.SeedSequence(0)])
    result = Simulator(NET, SimConfig()).run([episode], hooks)
    final = result.state.release_s[0]
    for name in planned_names:  # the plan is kept
        assert final[names.index(name)] == release[names.index(name)]
    inserted = names.index("F3")
    assert np.isfinite(result.state.arrive_s[0, inserted])
    hooks[0].verify()
    verify_plan(build_problem(sched, NET, OPTIONS), final, "online")

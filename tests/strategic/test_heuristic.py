"""Online heuristic DCB (Algorithm 1, multi-resource): admission rules and known cases."""

from __future__ import annotations

import math

import numpy as np

from deconflict.strategic import DCBBook, heuristic_releases, separate_departures, verify_plan
from deconflict.strategic.problem import window_index
from tests.strategic.helpers import NET, problem, schedule


def index(p, name):
    return int(np.flatnonzero(p.flight_id == name)[0])


def test_admit_moves_to_the_next_window_with_room_at_every_resource():
    # U and C reach N_2 in window 0; with C = 1 the second one waits for window 1 there.
    p = problem(["U", "C"], [0.0, 0.0], capacity=1)
    book = DCBBook(p)
    a, b = index(p, "F0"), index(p, "F1")
    assert book.admit(a) == 0.0
    r = book.admit(b)
    k_a = window_index(p.eta_s[a, 1], p.window_s)
    assert k_a == window_index(p.eta_s[b, 1], p.window_s) == 0
    assert window_index(r + p.eta_s[b, 1], p.window_s) == k_a + 1
    assert math.isclose(r, (k_a + 1) * p.window_s - p.eta_s[b, 1])  # at the window start


def test_fifo_queues_behind_the_origin_and_gap_filling_keeps_delta_both_sides():
    p = problem(["U", "U", "U"], [0.0, 500.0, 100.0], capacity=5, separation_s=40.0)
    book = DCBBook(p)
    first, late, mid = index(p, "F0"), index(p, "F1"), index(p, "F2")
    book.book(first, 0.0)
    book.book(late, 500.0)
    assert book.earliest(mid, 0.0, fifo=True) == 540.0  # behind the last booked
    assert book.earliest(mid, 0.0, fifo=False) == 100.0  # fits between, Δ either side
    assert book.earliest(mid, 470.0, fifo=False) == 540.0  # 470 is within Δ of 500


def test_request_time_is_never_beaten():
    p = problem(["U"], [10.0], capacity=3)
    assert DCBBook(p).admit(0, now_s=123.4) == 123.4


def test_capacity_at_least_the_flights_gives_only_separation_delays():
    sched = schedule(["U", "U", "D", "C", "C"], [0.0, 5.0, 3.0, 1.0, 2.0])
    p = problem(["U", "U", "D", "C", "C"], [0.0, 5.0, 3.0, 1.0, 2.0], capacity=5)
    expected = separate_departures(sched, NET, p.separation_s).release_s
    np.testing.assert_allclose(heuristic_releases(p), expected)


def test_capacity_one_puts_one_flight_per_window_at_each_resource():
    rng = np.random.default_rng(4)
    routes = list(rng.choice(["U", "D", "C"], size=8))
    p = problem(routes, list(rng.uniform(0, 120, size=8)), capacity=1)
    release = heuristic_releases(p)
    verify_plan(p, release, "heuristic")
    windows = p.windows(release)
    for j in range(2):
        k = windows[p.passes[:, j], j]
        assert np.unique(k).size == k.size

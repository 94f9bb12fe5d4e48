"""Every violation of capacity, Δ or R ≥ S is an error, never a warning."""

from __future__ import annotations

import numpy as np
import pytest

from deconflict.strategic import PlanError, heuristic_releases, occupancy, verify_plan
from tests.strategic.helpers import problem


@pytest.fixture
def p():
    return problem(["U", "U", "D", "C"], [0.0, 10.0, 0.0, 0.0], capacity=1)


def test_a_valid_plan_passes(p):
    verify_plan(p, heuristic_releases(p), "heuristic")


def test_release_before_schedule_is_an_error(p):
    release = heuristic_releases(p)
    release[int(np.argmax(p.scheduled_s))] = p.scheduled_s.max() - 1.0
    with pytest.raises(PlanError, match="before its schedule"):
        verify_plan(p, release, "test")


def test_separation_break_is_an_error(p):
    release = np.zeros(len(p)) + 5000.0 * np.arange(len(p))
    u = p.sequences[0]
    release[u[1]] = release[u[0]] + p.separation_s / 2
    with pytest.raises(PlanError, match="apart"):
        verify_plan(p, np.maximum(release, p.scheduled_s), "test")


def test_capacity_overflow_is_an_error(p):
    with pytest.raises(PlanError, match="capacity 1"):
        verify_plan(p, p.earliest_s, "test")  # everybody at once


def test_occupancy_counts_every_flight_once(p):
    occ = occupancy(p, heuristic_releases(p))
    assert [o.counts.sum() for o in occ] == [3, 4]
    assert all(o.peak <= o.capacity for o in occ)

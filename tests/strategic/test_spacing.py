"""Minimum time spacing at resources: the heuristic keeps it, the verifier catches a breach, and
the options refuse what cannot be planned."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deconflict.errors import InputError
from deconflict.strategic import PlanError, make_planner, verify_plan
from deconflict.strategic.heuristic import heuristic_releases
from deconflict.strategic.options import StrategicOptions
from tests.strategic.helpers import NET, problem, schedule


def passage_gaps(p, release):
    gaps = []
    for j in range(len(p.resource_ids)):
        on = np.flatnonzero(p.passes[:, j])
        gaps.append(np.diff(np.sort(release[on] + p.eta_s[on, j])))
    return gaps


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.lists(
        st.tuples(st.sampled_from(["U", "D", "C"]), st.floats(0, 600)), min_size=2, max_size=25
    ),
    st.sampled_from([None, 2, 4]),
    st.floats(5.0, 60.0),
)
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
    with pytest.raises(InputError, match="the MILP does not model spacing"):
        make_planner("milp", StrategicOptions(capacity=4, min_spacing_s=10.0))
    plan = make_planner("heuristic", StrategicOptions(min_spacing_s=10.0))(
        schedule(["U", "D"], [0.0, 0.0]), NET
    )
    assert plan.info["separation_s"] == 20.0  # Δ as without DCB

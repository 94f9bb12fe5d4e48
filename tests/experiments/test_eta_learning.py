"""Passage-time errors read from recorded trajectories, against the analytic ones."""

from __future__ import annotations

import numpy as np

from deconflict.demand import Schedule
from deconflict.experiments.eta_learning import passage_errors
from deconflict.sim import Episode, SimConfig, Simulator
from deconflict.sim.routes import RouteTable
from tests.factories import xy_network

BENT = xy_network(
    {"A": (0, 0), "K": (3000, 0), "Z": (3000, 4000), "B": (0, 6000), "M": (0, 9000)},
    {"R": ["A", "K", "Z"], "Q": ["B", "M"]},
)


def test_errors_are_the_departure_error_plus_the_speed_drift_at_every_waypoint():
    # flown without tactics, a flight released e late at (1 + g) × its speed passes the
    # waypoint at arc length s at R + e + s / ((1 + g) v): the error is e + τ (1/(1+g) − 1)
    speeds, planned_release = np.array([30.0, 33.0]), np.array([10.0, 25.0])
    late, factor = np.array([7.3, -4.1]), np.array([1.04, 0.97])
    nominal = Schedule(np.array(["F0", "F1"], dtype=object), np.array([0, 1]), np.zeros(2), speeds)
    flown = Schedule(
        nominal.flight_id, nominal.route, nominal.scheduled_departure_s, speeds * factor
    )
    config = SimConfig(record_trajectories=True, dt_s=1.0, decision_interval_s=1.0)
    result = Simulator(BENT, config).run([Episode(flown, planned_release + late)])
    tau, err = passage_errors(
        result, [Episode(nominal, planned_release)], RouteTable.from_network(BENT)
    )
    arcs = [np.array([0.0, 3000.0, 7000.0]), np.array([0.0, 3000.0])]
    want_tau = np.concatenate([a / v for a, v in zip(arcs, speeds, strict=True)])
    want_err = np.concatenate(
        [e + a / v * (1 / f - 1) for a, v, e, f in zip(arcs, speeds, late, factor, strict=True)]
    )
    np.testing.assert_allclose(tau, want_tau)
    np.testing.assert_allclose(err, want_err, atol=0.05)  # linear inside the step that turns at K


def test_a_plan_flown_as_planned_has_no_error():
    speeds = np.array([30.0, 36.0])
    schedule = Schedule(np.array(["F0", "F1"], dtype=object), np.array([0, 0]), np.zeros(2), speeds)
    episode = Episode(schedule, np.array([0.0, 40.0]))
    config = SimConfig(record_trajectories=True)
    result = Simulator(BENT, config).run([episode])
    _, err = passage_errors(result, [episode], RouteTable.from_network(BENT))
    assert err.size == 6
    assert np.max(np.abs(err)) < 0.05

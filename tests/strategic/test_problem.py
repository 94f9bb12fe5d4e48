"""DCB instances: ETAs, capacities, windows, and the errors a user can cause."""

from __future__ import annotations

import numpy as np
import pytest

from deconflict.errors import InputError
from deconflict.strategic import StrategicOptions, build_problem, window_index
from deconflict.strategic.problem import PAPER_ETA_S
from tests.factories import xy_network
from tests.strategic.helpers import NET, problem, schedule


def test_geometry_eta_is_arc_length_over_cruise_speed():
    p = problem(["U", "C"], [0.0, 10.0], [64.0, 70.0], capacity=3)
    offsets = NET.resource_offsets_m()
    u, c = NET.route_index["U"], NET.route_index["C"]
    i_u = int(np.flatnonzero(p.flight_id == "F0")[0])
    i_c = int(np.flatnonzero(p.flight_id == "F1")[0])
    np.testing.assert_allclose(p.eta_s[i_u], offsets[u] / (64 * 0.514444))
    assert np.isnan(p.eta_s[i_c, 0])  # C does not pass N_1
    np.testing.assert_allclose(p.eta_s[i_c, 1], offsets[c, 1] / (70 * 0.514444))


def test_paper_eta_preset_uses_the_authors_fixed_times():
    p = problem(["U", "D", "C"], [0.0, 0.0, 0.0], capacity=3, eta_mode="paper")
    by_route = dict(zip(p.flight_id, p.eta_s.tolist(), strict=True))
    assert by_route["F0"] == [PAPER_ETA_S[("U", "N_1")], PAPER_ETA_S[("U", "N_2")]]
    assert np.isnan(by_route["F2"][0]) and by_route["F2"][1] == 150.0


def test_paper_preset_on_another_network_names_what_is_missing():
    net = xy_network({"A": (0, 0), "M": (3000, 0), "Z": (6000, 0)}, {"R": ["A", "M", "Z"]}, ["M"])
    sched = schedule(["R"], [0.0], network=net)
    with pytest.raises(InputError, match="route R at resource M"):
        build_problem(sched, net, StrategicOptions(capacity=2, eta_mode="paper"))


def test_separation_rule_and_capacity_precedence():
    assert problem(["U"], [0.0], capacity=7).separation_s == 28.0  # ⌊200 / 7⌋
    assert problem(["U"], [0.0], capacity=11).separation_s == 20.0  # max(18, 20)
    assert problem(["U"], [0.0], capacity=4, separation_s=5.0).separation_s == 5.0
    p = problem(["U"], [0.0], capacity=4, resource_capacity={"N_2": 2})
    assert dict(zip(p.resource_ids, p.capacity.tolist(), strict=True)) == {"N_1": 4, "N_2": 2}
    only = problem(["U"], [0.0], resource_capacity={"N_2": 2})
    assert only.resource_ids == ("N_2",) and only.separation_s == 100.0


def test_a_capacity_at_any_waypoint_on_a_route_makes_it_a_resource():
    p = problem(["U", "C"], [0.0, 0.0], resource_capacity={"N_3": 1})
    assert p.resource_ids == ("N_3",) and p.passes[:, 0].tolist() == [True, False]


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"capacity": 0}, r"capacity \(--capacity.*must be >= 1"),
        ({"capacity": 2, "window_s": 0.0}, r"--window\) must be in \(0, "),
        ({"capacity": 2, "window_s": -5.0}, r"--window\) must be in \(0, "),
        ({"capacity": 2, "eta_mode": "fast"}, "unknown ETA mode"),
        ({"resource_capacity": {"N_2": 0}}, "integer >= 1"),
        ({"capacity": 2, "mip_gap": 1.5}, "gap"),
    ],
)
def test_bad_options_are_input_errors(options, message):
    with pytest.raises(InputError, match=message):
        StrategicOptions(**options)


def test_resource_off_every_route_and_missing_capacity_are_input_errors():
    with pytest.raises(InputError, match="'M_9' is not on any route"):
        problem(["U"], [0.0], resource_capacity={"M_9": 2})
    with pytest.raises(InputError, match="DCB needs a capacity"):
        problem(["U"], [0.0])


def test_window_index_puts_a_boundary_arrival_in_the_later_window():
    w = 200.0
    assert window_index(399.99999, w) == 1
    assert window_index(400.0, w) == 2
    assert window_index((2 * w - 108.3) + 108.3, w) == 2  # float round trip of a window start

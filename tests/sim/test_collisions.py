"""Collisions end flights (``on_mac``), sampled-instant counts and paper-basis flight hours."""

from __future__ import annotations

import numpy as np
import pytest

from deconflict.sim import SimConfig, Simulator
from deconflict.sim.routes import RouteTable
from deconflict.sim.separation import LEVELS
from tests.factories import episode, xy_network

MAC = LEVELS.index("mac")


def three_in_trail():
    """A fast flight catches a slow one at 3 km; a third flight follows far behind the fast one."""
    net = xy_network({"O": (0.0, 0.0), "D": (9000.0, 0.0)}, {"R": ["O", "D"]})
    # flight 0: 20 m/s from t = 0; flight 1: 30 m/s from t = 50 s -> meets flight 0 at t = 150 s,
    # s = 3000 m; flight 2: 20 m/s from t = 120 s, far behind.
    return net, episode(net, ["R", "R", "R"], [0.0, 50.0, 120.0], [20.0, 30.0, 20.0])


@pytest.mark.parametrize(
    ("mode", "collided"),
    [("remove-both", [True, True, False]), ("remove-follower", [False, True, False])],
)
def test_collision_removes_the_aircraft_and_nothing_after_counts(mode, collided):
    net, ep = three_in_trail()
    result = Simulator(net, SimConfig(on_mac=mode)).run([ep])
    st = result.state
    assert (~np.isnan(st.collide_s[0])).tolist() == collided
    assert st.collide_s[0, 1] == pytest.approx(150.0)
    assert np.isnan(st.arrive_s[0, 1])  # a collided flight never arrives
    assert np.isnan(st.arrive_s[0, 0]) == collided[0]
    ev = result.events
    # exactly one MAC, and no event of a removed flight ends after its collision
    assert np.count_nonzero(ev["level"] == MAC) == 1
    for a, b, last in zip(ev["flight_a"], ev["flight_b"], ev["last_step"], strict=True):
        for f in (a, b):
            if collided[f]:
                assert last <= 150
    assert not np.isnan(st.arrive_s[0, 2])


def test_continue_mode_flies_through():
    net, ep = three_in_trail()
    result = Simulator(net, SimConfig(on_mac="continue")).run([ep])
    assert np.isnan(result.state.collide_s).all()
    assert not np.isnan(result.state.arrive_s).any()
    nmac = (result.events["level"] == LEVELS.index("nmac")) & (result.events["flight_b"] == 1)
    # flying on, the pair stays inside 150 m for 2 · 150 m / 10 m/s = 30 s
    first, last = result.events["first_step"][nmac][0], result.events["last_step"][nmac][0]
    assert last - first + 1 >= 29


def test_collision_before_another_one_prevents_it():
    """Flight 1 collides with 0; flight 2 would have hit 1 later but 1 has left by then."""
    net = xy_network({"O": (0.0, 0.0), "D": (9000.0, 0.0)}, {"R": ["O", "D"]})
    ep = episode(net, ["R", "R", "R"], [0.0, 50.0, 70.0], [20.0, 30.0, 33.0])
    both = Simulator(net, SimConfig(on_mac="remove-both")).run([ep])
    macs = both.events["level"] == MAC
    assert np.count_nonzero(macs) == 1
    assert (~np.isnan(both.state.collide_s[0])).tolist() == [True, True, False]


def test_sampled_instants_miss_a_pass_between_samples():
    """A head-on pass inside 150 m only between two 5 s instants counts as an NMAC encounter
    and in every 1 s sample it spans, but at no decision instant."""
    v = 30.0
    net = xy_network(
        {"P": (0.0, 0.0), "Q": (4050.0, 0.0), "P2": (0.0, 100.0), "Q2": (4050.0, 100.0)},
        {"PQ": ["P", "Q"], "QP": ["Q2", "P2"]},
    )
    # parallel tracks 100 m apart, 60 m/s closure: inside 150 m while the along-track gap is
    # below 111.8 m, i.e. for 3.73 s centred on t = 4050 / 60 = 67.5 s -> inside at the
    # whole seconds 66..69, never at a multiple of 5 s.
    result = Simulator(net, SimConfig(on_mac="continue")).run(
        [episode(net, ["PQ", "QP"], [0.0, 0.0], [v, v])]
    )
    nmac = LEVELS.index("nmac")
    assert np.count_nonzero(result.events["level"] == nmac) == 1
    assert result.samples_1s[0, nmac] == 4
    assert result.samples_decision[0, nmac] == 0
    lowc = LEVELS.index("lowc")
    # inside 500 m while the gap is below 489.9 m: t in (59.3, 75.7), the whole seconds
    # 60..75, of which 60, 65, 70 and 75 are decision instants
    assert result.samples_1s[0, lowc] == 16
    assert result.samples_decision[0, lowc] == 4


def test_paper_hours_end_100_m_past_the_last_inner_waypoint():
    net = xy_network(
        {"O": (0.0, 0.0), "M": (3000.0, 0.0), "D": (3000.0, 2000.0), "E": (0.0, 5000.0)},
        {"R3": ["O", "M", "D"], "R2": ["O", "E"]},
    )
    table = RouteTable.from_network(net)
    end = table.paper_hours_end_m(100.0)
    assert end.tolist() == [pytest.approx(3100.0), pytest.approx(5000.0)]
    result = Simulator(net).run([episode(net, ["R3", "R2"], [10.0, 0.0], [20.0, 25.0])])
    st = result.state
    assert st.mark_s[0].tolist() == [pytest.approx(10.0 + 3100.0 / 20.0), pytest.approx(200.0)]
    assert st.arrive_s[0, 1] == pytest.approx(200.0)

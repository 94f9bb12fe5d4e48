"""Analytic physics of the simulator: head-on, crossing, sub-step MAC, overtaking, kinematics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deconflict.sim import Controls, SimConfig, Simulator, TrafficState
from deconflict.sim.separation import LEVELS
from tests.factories import episode, xy_network

L = 3000.0


def crossing_network():
    """Route A west->east and route B south->north, crossing at the origin."""
    return xy_network(
        {"AW": (-L, 0.0), "AE": (L, 0.0), "BS": (0.0, -L), "BN": (0.0, L), "X": (0.0, 0.0)},
        {"A": ["AW", "X", "AE"], "B": ["BS", "X", "BN"]},
        resources=["X"],
    )


def events_at(result, level: str) -> dict[str, np.ndarray]:
    ev = result.events
    keep = ev["level"] == LEVELS.index(level)
    return {k: v[keep] for k, v in ev.items()}


def test_head_on_pair_meets_at_d_over_closing_speed():
    d, v = 4000.0, 30.0
    net = xy_network({"P": (0.0, 0.0), "Q": (d, 0.0)}, {"PQ": ["P", "Q"], "QP": ["Q", "P"]})
    result = Simulator(net).run([episode(net, ["PQ", "QP"], [0.0, 0.0], [v, v])])
    mac = events_at(result, "mac")
    assert len(mac["episode"]) == 1
    assert mac["min_distance_m"][0] == pytest.approx(0.0, abs=1e-6)
    assert mac["t_min_s"][0] == pytest.approx(d / (2 * v))


def test_crossing_minimum_distance_is_exact():
    v, lag = 30.0, 2.0  # B leaves 2 s after A: miss distance v·lag/√2
    net = crossing_network()
    result = Simulator(net).run([episode(net, ["A", "B"], [0.0, lag], [v, v])])
    nmac = events_at(result, "nmac")
    assert len(nmac["episode"]) == 1
    assert nmac["min_distance_m"][0] == pytest.approx(v * lag / np.sqrt(2))
    assert nmac["t_min_s"][0] == pytest.approx(L / v + lag / 2)
    assert len(events_at(result, "mac")["episode"]) == 0


def test_mac_between_two_samples_is_registered():
    # Miss distance 35 · 0.2 / √2 ≈ 4.95 m, reached half-way between two 1 s samples.
    v, lag = 35.0, 0.2
    net = crossing_network()
    cfg = SimConfig(record_trajectories=True)
    result = Simulator(net, cfg).run([episode(net, ["A", "B"], [0.4, 0.4 + lag], [v, v])])
    xy = result.trajectories.xy_m[:, 0]  # (n_t, 2 flights, 2)
    sampled = np.hypot(*(xy[:, 0] - xy[:, 1]).T)
    assert np.nanmin(sampled) > 10.0  # the 1 s samples never see the MAC ...
    mac = events_at(result, "mac")
    assert len(mac["episode"]) == 1  # ... the exact kernel does
    assert mac["min_distance_m"][0] == pytest.approx(v * lag / np.sqrt(2))


class SlowDownFlight:
    """Decision hook: command one flight to a speed from a given time on."""

    def __init__(self, flight: int, speed_mps: float, from_s: float) -> None:
        self.flight, self.speed_mps, self.from_s = flight, speed_mps, from_s

    def __call__(self, t_s: float, state: TrafficState) -> Controls | None:
        if t_s < self.from_s:
            return None
        target = np.full(state.shape, np.nan)
        target[:, self.flight] = self.speed_mps
        return Controls(target_speed_mps=target)


def in_trail_network():
    return xy_network({"O": (0.0, 0.0), "D": (6000.0, 0.0)}, {"R": ["O", "D"]})


def test_overtaking_without_intervention_is_a_mac():
    net = in_trail_network()
    ep = episode(net, ["R", "R"], [0.0, 10.0], [20.0, 35.0])
    result = Simulator(net, SimConfig(on_mac="continue")).run([ep])
    mac = events_at(result, "mac")
    assert len(mac["episode"]) == 1
    assert mac["t_min_s"][0] == pytest.approx(10.0 + 200.0 / 15.0)  # gap 200 m closed at 15 m/s
    # By default the collision ends both flights in the first step within 10 m: the gap is
    # 5 m at t = 23 s, the end of that step, its closest approach.
    ended = Simulator(net).run([ep])
    mac = events_at(ended, "mac")
    assert mac["t_min_s"].tolist() == [pytest.approx(23.0)]
    assert mac["min_distance_m"][0] == pytest.approx(5.0)
    assert ended.state.collide_s[0].tolist() == [pytest.approx(23.0)] * 2


def test_overtaking_prevented_under_acceleration_limit():
    # At t = 15 s the follower is 125 m behind; braking 35 -> 20 m/s at 3.5 m/s² closes
    # 15² / (2 · 3.5) m more, so the closest approach is 125 − 32.14 m.
    net = in_trail_network()
    hook = SlowDownFlight(1, 20.0, from_s=15.0)
    result = Simulator(net).run([episode(net, ["R", "R"], [0.0, 10.0], [20.0, 35.0])], [hook])
    assert len(events_at(result, "mac")["episode"]) == 0
    nmac = events_at(result, "nmac")
    assert nmac["min_distance_m"][0] == pytest.approx(125.0 - 15.0**2 / (2 * 3.5))
    # The gap stops shrinking once the follower has slowed to 20 m/s (then it stays constant).
    assert nmac["t_min_s"][0] >= 15.0 + 15.0 / 3.5 - 1e-6
    assert result.state.alerts[0].tolist() == [0, 1]  # one speed change, counted once


def test_constant_speed_and_arrival_time():
    net = in_trail_network()
    cfg = SimConfig(record_trajectories=True)
    result = Simulator(net, cfg).run([episode(net, ["R"], [2.5], [33.0])])
    x = result.trajectories.xy_m[:, 0, 0, 0]
    t = result.trajectories.t_s
    flying = ~np.isnan(x)
    np.testing.assert_allclose(x[flying], 33.0 * (t[flying] - 2.5))
    assert result.state.arrive_s[0, 0] == pytest.approx(2.5 + 6000.0 / 33.0)
    assert result.state.depart_s[0, 0] == pytest.approx(2.5)


def test_turn_inside_a_step_is_followed_exactly():
    # Route turns 90° at X; a flight passing X mid-step must be at the analytic point.
    net = crossing_network()
    turn = xy_network({"W": (-L, 0.0), "X": (0.0, 0.0), "N": (0.0, L)}, {"T": ["W", "X", "N"]})
    del net
    cfg = SimConfig(record_trajectories=True)
    result = Simulator(turn, cfg).run([episode(turn, ["T"], [0.5], [30.0])])
    t = result.trajectories.t_s
    s = 30.0 * (t - 0.5)
    xy = result.trajectories.xy_m[:, 0, 0]
    after = (s > L) & (s < 2 * L)
    np.testing.assert_allclose(xy[after, 0], 0.0, atol=1e-3)
    np.testing.assert_allclose(xy[after, 1], s[after] - L, rtol=1e-6)


def test_inactive_flights_never_appear_in_events():
    net = crossing_network()
    # F1 departs long after F0 crossed X: no encounter at all.
    result = Simulator(net).run([episode(net, ["A", "B"], [0.0, 500.0], [30.0, 30.0])])
    assert len(result.events["episode"]) == 0


@settings(max_examples=25, deadline=None)
@given(
    v_a=st.floats(10.0, 36.0),
    v_b=st.floats(10.0, 36.0),
    lag=st.floats(-20.0, 20.0),
    angle=st.floats(20.0, 160.0),
)
def test_exact_minimum_matches_fine_sampling(v_a, v_b, lag, angle):
    """The kernel's minimum distance equals a 1 ms brute-force scan of the analytic paths
    (flying on through a MAC, as the scan does)."""
    a = np.radians(angle)
    net = xy_network(
        {
            "AW": (-L, 0.0),
            "AE": (L, 0.0),
            "X": (0.0, 0.0),
            "B0": (-L * np.cos(a), -L * np.sin(a)),
            "B1": (L * np.cos(a), L * np.sin(a)),
        },
        {"A": ["AW", "X", "AE"], "B": ["B0", "X", "B1"]},
    )
    dep = (max(0.0, -lag), max(0.0, lag))
    sim = Simulator(net, SimConfig(on_mac="continue"))
    result = sim.run([episode(net, ["A", "B"], dep, [v_a, v_b])])
    t = np.arange(0.0, 2 * L / min(v_a, v_b), 1e-3)
    sa = np.clip(v_a * (t - dep[0]), 0, 2 * L)
    sb = np.clip(v_b * (t - dep[1]), 0, 2 * L)
    both = (t >= max(dep)) & (sa < 2 * L) & (sb < 2 * L)
    pa = np.stack([sa - L, np.zeros_like(sa)], axis=1)
    pb = np.stack([(sb - L) * np.cos(a), (sb - L) * np.sin(a)], axis=1)
    brute = np.hypot(*(pa - pb)[both].T).min()
    lowc = events_at(result, "lowc")
    if brute < 499.0:
        assert lowc["min_distance_m"].min() == pytest.approx(brute, abs=0.05)
    elif brute > 501.0:
        assert len(lowc["episode"]) == 0

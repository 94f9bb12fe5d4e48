"""Intruder detection on constructed geometries: in-trail, merge, crossing, divergence."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deconflict.airspace import Network
from deconflict.errors import InputError
from deconflict.sim import TrafficState
from deconflict.tactical.detection import ConflictPoints, IntruderDetector, Intruders
from tests.factories import xy_network
from tests.tactical.tactical_helpers import at, traffic


def detect(
    net: Network,
    state: TrafficState,
    mode: str = "forward",
    range_m: float = 1500.0,
    k_max: int | None = None,
) -> Intruders:
    return IntruderDetector(net, mode, range_m, k_max).detect(
        state.airborne, state.route, state.s_m, state.xy_m
    )


def seen(found: Intruders) -> list[list[int]]:
    """Intruder slots per ownship (episode 0), nearest first."""
    return [
        [int(j) for j, m in zip(row, mask, strict=True) if m]
        for row, mask in zip(found.index[0], found.mask[0], strict=True)
    ]


def test_conflict_points_of_the_paper_network(paper_net: Network) -> None:
    points = ConflictPoints.from_network(paper_net)
    u, d, c = (paper_net.route_index[r] for r in "UDC")
    route_u = paper_net.routes[u]
    n1, n2, n3 = (route_u.arc_length_at(w) for w in ("N_1", "N_2", "N_3"))
    np.testing.assert_allclose(points.own_m[u, d, :3], [n1, n2, n3])  # merge, shared legs
    np.testing.assert_allclose(points.other_m[u, d, :3], [n1, n2, n3])
    s_c = paper_net.routes[c].arc_length_at("N_2")
    assert np.count_nonzero(~np.isnan(points.own_m[u, c])) == 1  # one crossing
    np.testing.assert_allclose([points.own_m[u, c, 0], points.other_m[u, c, 0]], [n2, s_c])
    np.testing.assert_allclose([points.own_m[c, u, 0], points.other_m[c, u, 0]], [s_c, n2])
    np.testing.assert_allclose(points.own_m[u, u], route_u.cumulative_m)  # itself: vertices


def test_conflict_points_mid_leg_crossing_and_partial_overlap() -> None:
    net = xy_network(
        {
            "W": (-2000, 0),
            "E": (2000, 0),
            "S": (0, -2000),
            "N": (0, 2000),
            "P": (-1000, 0),
            "Q": (1000, 0),
            "T": (1000, 1000),
        },
        {"X": ["W", "E"], "Y": ["S", "N"], "Z": ["P", "Q", "T"]},
    )
    points = ConflictPoints.from_network(net)
    x, y, z = (net.route_index[r] for r in "XYZ")
    np.testing.assert_allclose([points.own_m[x, y, 0], points.other_m[x, y, 0]], [2000, 2000])
    # Z runs along X from x = -1000 to 1000, then turns off: the overlap's two ends.
    np.testing.assert_allclose(points.own_m[x, z, :2], [1000, 3000])
    np.testing.assert_allclose(points.other_m[x, z, :2], [0, 2000])


def test_in_trail_only_the_follower_sees_the_leader(straight_net: Network) -> None:
    state = traffic(straight_net, ["R", "R", "R"], [2000.0, 1500.0, 1200.0])
    assert seen(detect(straight_net, state)) == [[], [0], [1, 0]]  # nearest first
    assert seen(detect(straight_net, state, "all")) == [[1, 2], [2, 0], [1, 0]]
    found = detect(straight_net, state)
    np.testing.assert_allclose(found.distance_m[0, 2, :2], [300.0, 800.0])
    np.testing.assert_allclose(found.rel_xy_m[0, 2, 0], [300.0, 0.0])
    np.testing.assert_allclose(found.own_to_conflict_m[0, 1, 0], 20_000 - 1500.0)
    np.testing.assert_allclose(found.intruder_to_conflict_m[0, 1, 0], 20_000 - 2000.0)
    assert found.nearest_m[0, 0] == np.inf and found.count[0].tolist() == [0, 1, 2]


def test_merge_at_n1_the_aircraft_nearer_the_merge_leads(paper_net: Network) -> None:
    before = traffic(
        paper_net, ["U", "D"], [at(paper_net, "U", "N_1", -300), at(paper_net, "D", "N_1", -500)]
    )
    assert seen(detect(paper_net, before)) == [[], [0]]
    # The leader keeps leading after the merge, on the shared legs.
    after = traffic(
        paper_net, ["U", "D"], [at(paper_net, "U", "N_1", 100), at(paper_net, "D", "N_1", -400)]
    )
    assert seen(detect(paper_net, after)) == [[], [0]]
    swapped = traffic(
        paper_net, ["U", "D"], [at(paper_net, "U", "N_1", -500), at(paper_net, "D", "N_1", -300)]
    )
    assert seen(detect(paper_net, swapped)) == [[1], []]


def test_crossing_at_n2_the_aircraft_nearer_the_crossing_leads(paper_net: Network) -> None:
    state = traffic(
        paper_net, ["U", "C"], [at(paper_net, "U", "N_2", -300), at(paper_net, "C", "N_2", -600)]
    )
    assert seen(detect(paper_net, state)) == [[], [0]]
    state = traffic(
        paper_net, ["U", "C"], [at(paper_net, "U", "N_2", -600), at(paper_net, "C", "N_2", -300)]
    )
    assert seen(detect(paper_net, state)) == [[1], []]


def test_diverging_after_a_shared_point_they_no_longer_see_each_other(paper_net: Network) -> None:
    state = traffic(
        paper_net, ["U", "C"], [at(paper_net, "U", "N_2", 200), at(paper_net, "C", "N_2", 200)]
    )
    assert seen(detect(paper_net, state)) == [[], []]
    assert seen(detect(paper_net, state, "all")) == [[1], [0]]  # 283 m apart


def test_an_exact_tie_goes_to_the_lower_slot(paper_net: Network) -> None:
    state = traffic(
        paper_net, ["U", "D"], [at(paper_net, "U", "N_1", -400), at(paper_net, "D", "N_1", -400)]
    )
    assert seen(detect(paper_net, state)) == [[], [0]]


def test_range_and_airborne_limit_what_is_seen(straight_net: Network) -> None:
    state = traffic(straight_net, ["R"] * 3, [3000.0, 1000.0, 900.0], airborne=[True, True, False])
    assert seen(detect(straight_net, state, range_m=1500.0)) == [[], [], []]
    assert seen(detect(straight_net, state, range_m=2500.0)) == [[], [0], []]
    assert seen(detect(straight_net, state, "all", range_m=2500.0, k_max=1)) == [[1], [0], []]
    with pytest.raises(InputError, match="range"):
        IntruderDetector(straight_net, "forward", -1.0)
    with pytest.raises(InputError, match="detection mode"):
        IntruderDetector(straight_net, "behind")


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from("UDC"), st.floats(0.0, 1.0)), min_size=2, max_size=8))
def test_forward_relation_is_strict_and_sorted(
    paper_net: Network, flights: list[tuple[str, float]]
) -> None:
    """No pair watches each other; same-route pairs in range: exactly one watches the other."""
    routes = [r for r, _ in flights]
    lengths = [paper_net.routes[paper_net.route_index[r]].length_m for r in routes]
    state = traffic(
        paper_net,
        routes,
        [f * (length - 1.0) for (_, f), length in zip(flights, lengths, strict=True)],
    )
    found = detect(paper_net, state, range_m=3000.0)
    n = len(flights)
    watch = np.zeros((n, n), bool)
    for i, row in enumerate(seen(found)):
        watch[i, row] = True
    assert not np.any(watch & watch.T)
    dist = np.hypot(*(state.xy_m[0, None] - state.xy_m[0, :, None]).transpose(2, 0, 1))
    for i in range(n):
        for j in range(i + 1, n):
            if routes[i] == routes[j] and dist[i, j] <= 3000.0:
                assert watch[i, j] != watch[j, i]
    assert np.all(np.diff(found.mask[0].astype(int), axis=-1) <= 0)  # real entries first
    d = np.where(found.mask[0], found.distance_m[0], 1e18)
    assert np.all(np.diff(d, axis=-1) >= 0)  # nearest first
    everyone = detect(paper_net, state, "all", range_m=3000.0)
    assert everyone.count[0].tolist() == [int((dist[i] <= 3000).sum() - 1) for i in range(n)]

"""The two scenarios of different geometry beside icm-paper-v1: merges only, crossings only."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from deconflict.airspace import builtin_scenarios, load_scenario
from deconflict.tactical.detection import ConflictPoints
from tests.cli_helpers import run_cli


def _legs(route) -> set[tuple[str, str]]:
    ids = route.waypoint_ids
    return set(zip(ids[:-1], ids[1:], strict=True))


def test_merges_only_every_pair_shares_its_trunk_and_nothing_crosses():
    net = load_scenario("merges-v1")
    assert len(net.routes) == 3 and net.resource_ids == ("N_1", "N_2")
    for a, b in itertools.combinations(net.routes, 2):
        # they meet once, at the merge, and fly the rest of the way on the same legs
        first = next(w for w in a.waypoint_ids if w in b.waypoint_ids)
        tail_a = a.waypoint_ids[a.waypoint_ids.index(first) :]
        tail_b = b.waypoint_ids[b.waypoint_ids.index(first) :]
        assert tail_a == tail_b and len(tail_a) >= 2
    points = ConflictPoints.from_network(net)
    # every meeting point of two routes is a waypoint they share: no two legs cross
    for i, j in itertools.permutations(range(3), 2):
        a, b = net.routes[i], net.routes[j]
        shared = [a.arc_length_at(w) for w in a.waypoint_ids if w in b.waypoint_ids]
        met = points.own_m[i, j][~np.isnan(points.own_m[i, j])]
        assert met.size and all(min(abs(s - x) for x in shared) < 1.0 for s in met)


def test_crossings_only_no_two_routes_share_a_leg():
    net = load_scenario("crossings-v1")
    assert len(net.routes) == 3 and net.resource_ids == ("X_1", "X_2")
    for a, b in itertools.combinations(net.routes, 2):
        assert not _legs(a) & _legs(b)
        assert a.destination != b.destination
    h, v, w = net.routes
    for cross, other in (("X_1", v), ("X_2", w)):
        k_h, k_o = h.waypoint_ids.index(cross), other.waypoint_ids.index(cross)
        a = np.diff(h.xy_m[k_h : k_h + 2], axis=0)[0]
        b = np.diff(other.xy_m[k_o : k_o + 2], axis=0)[0]
        angle = np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))
        assert angle == pytest.approx(90.0, abs=0.5)
    # size like icm-paper-v1: routes of 5.5-8.5 km
    lengths = [r.length_m for r in net.routes]
    assert min(lengths) > 5000 and max(lengths) < 9000


@pytest.mark.parametrize("name", ["merges-v1", "crossings-v1"])
def test_listed_and_shown_by_the_cli(name, capsys):
    assert name in builtin_scenarios()
    assert name in run_cli(["scenario", "list"], capsys).out
    shown = run_cli(["scenario", "show", name], capsys)
    assert shown.code == 0 and name in shown.out


@pytest.mark.parametrize("name", ["merges-v1", "crossings-v1"])
def test_each_ships_its_own_measured_p_mac_given_nmac(name):
    from deconflict.airspace.scenarios import safety_constants_path
    from deconflict.metrics.basis import get_basis, resolve_mac_model

    path = safety_constants_path(name)
    assert path is not None and path.name == f"{name}.pmac.json"
    model = resolve_mac_model(None, get_basis("default"), name, path)
    # read, checked to be measured on this network, and not icm-paper-v1's values
    assert model.p_values and all(v.scenario == name for v in model.p_values)
    encounter = json.loads(path.read_text())["bases"]["encounter"]["p_mac_given_nmac"]
    assert 0 < encounter < 1 and encounter != pytest.approx(0.2641, abs=1e-3)

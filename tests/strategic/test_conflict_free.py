"""Conflict-free plans: exact forbidden offsets, both planners, and the simulator's verdict."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from deconflict.airspace import load_scenario
from deconflict.demand import Schedule, generate_schedule
from deconflict.sim import Episode, SimConfig, Simulator
from deconflict.sim.separation import LEVELS
from deconflict.strategic import StrategicOptions, make_planner
from deconflict.strategic.conflictfree import (
    ConflictFreeBook,
    first_come_releases,
    merged_intervals,
    solve_conflict_free_milp,
    verify_conflict_free,
)
from deconflict.strategic.pairs import Trajectories, leg_pair_offsets, min_distances
from deconflict.strategic.verify import PlanError
from tests.cli_helpers import run_cli
from tests.factories import xy_network

CROSS = xy_network(
    {"W": (0, 1000), "E": (6000, 1000), "S": (2500, -2000), "N": (3500, 4000)},
    {"WE": ["W", "E"], "SN": ["S", "N"]},
)
"""Two straight routes crossing at a shallow-ish angle."""
TRAIL = xy_network(
    {"A": (0, 0), "K": (3000, 0), "Z": (3000, 4000)},
    {"R": ["A", "K", "Z"], "Q": ["A", "K", "Z"]},
)
"""One bent route flown twice (in-trail pairs, overtakes when speeds differ)."""


def _traj(network, routes, speeds, scheduled=None) -> Trajectories:
    n = len(routes)
    schedule = Schedule(
        np.array([f"F{k}" for k in range(n)], dtype=object),
        np.array([network.route_index[r] for r in routes]),
        np.zeros(n) if scheduled is None else np.asarray(scheduled, dtype=float),
        np.asarray(speeds, dtype=float),
    )
    return Trajectories.of(schedule, network)


def _sampled_min_distance(traj: Trajectories, delta: float, dt: float = 0.01) -> float:
    """Flight 0 released at 0, flight 1 at ``delta``: least distance over a fine time grid."""
    rt = traj.routes
    end = max(traj.duration_s[0], delta + traj.duration_s[1])
    t = np.arange(min(0.0, delta), end + dt, dt)
    s0, s1 = traj.speed_mps[0] * t, traj.speed_mps[1] * (t - delta)
    both = (s0 >= 0) & (s0 <= rt.length_m[traj.route[0]])
    both &= (s1 >= 0) & (s1 <= rt.length_m[traj.route[1]])
    if not both.any():
        return np.inf
    p0 = rt.position(np.full(both.sum(), traj.route[0]), s0[both])
    p1 = rt.position(np.full(both.sum(), traj.route[1]), s1[both])
    return float(np.min(np.hypot(*(p0 - p1).T)))


@pytest.mark.parametrize(
    "network, routes, speeds",
    [
        (CROSS, ["WE", "SN"], [33.0, 36.0]),
        (CROSS, ["SN", "WE"], [36.0, 30.0]),
        (TRAIL, ["R", "Q"], [33.0, 36.0]),  # the faster one behind overtakes
        (TRAIL, ["R", "R"], [36.0, 33.0]),
    ],
)
def test_forbidden_offsets_match_a_brute_force_scan(network, routes, speeds):
    traj = _traj(network, routes, speeds)
    d = 300.0
    lo, hi = leg_pair_offsets(traj, np.array([0]), np.array([1]), d)
    forbidden = merged_intervals(lo[0].ravel(), hi[0].ravel())
    assert forbidden, "these pairs do conflict for some offset"
    for delta in np.arange(-250.0, 250.0, 1.7):
        sampled = _sampled_min_distance(traj, float(delta))
        inside = any(a < delta < b for a, b in forbidden)
        if sampled < d - 2.0:
            assert inside, (delta, sampled, forbidden)
        elif sampled > d + 2.0:
            assert not inside, (delta, sampled, forbidden)
    # and the exact check agrees at interval ends: distance D there, below it just inside
    for a, b in forbidden:
        for edge, step in ((a, 0.05), (b, -0.05)):
            release = np.array([0.0, edge])
            assert min_distances(traj, release, [0], [1])[0] >= d - 1e-6
            release = np.array([0.0, edge + step])
            assert min_distances(traj, release, [0], [1])[0] < d


def test_in_trail_same_speed_forbids_d_over_v_and_more_across_a_corner():
    straight = _traj(CROSS, ["WE", "WE"], [30.0, 30.0])
    lo, hi = leg_pair_offsets(straight, np.array([0]), np.array([1]), 150.0)
    (a, b), *rest = merged_intervals(lo[0].ravel(), hi[0].ravel())
    assert not rest
    np.testing.assert_allclose([a, b], [-5.0, 5.0], atol=1e-9)
    # at TRAIL's right-angle turn the follower cuts across to the leader: 150 m is kept only
    # with v δ / √2 ≥ 150 m, a forbidden interval √2 times wider
    bent = _traj(TRAIL, ["R", "R"], [30.0, 30.0])
    lo, hi = leg_pair_offsets(bent, np.array([0]), np.array([1]), 150.0)
    (a, b), *rest = merged_intervals(lo[0].ravel(), hi[0].ravel())
    assert not rest
    np.testing.assert_allclose([a, b], [-5 * np.sqrt(2), 5 * np.sqrt(2)], atol=1e-9)


def test_the_book_releases_at_the_earliest_free_time_and_never_early():
    traj = _traj(CROSS, ["WE", "WE", "WE"], [30.0, 30.0, 30.0], scheduled=[0.0, 1.0, 2.0])
    book = ConflictFreeBook(traj, 150.0)
    assert book.admit(0) == 0.0
    assert book.admit(1) == pytest.approx(5.0, abs=2e-3)  # 150 m behind at 30 m/s
    assert book.admit(2, now_s=20.0) == 20.0  # already free when it asks
    verify_conflict_free(traj, book.release_s, 150.0)


def test_the_verifier_refuses_a_plan_that_loses_separation():
    traj = _traj(CROSS, ["WE", "SN"], [33.0, 33.0])
    lo, hi = leg_pair_offsets(traj, np.array([0]), np.array([1]), 500.0)
    a, b = merged_intervals(lo[0].ravel(), hi[0].ravel())[0]
    with pytest.raises(PlanError, match=r"closer than 500 m \(flights (F0 and F1|F1 and F0): "):
        verify_conflict_free(traj, np.array([100.0, 100.0 + (a + b) / 2]), 500.0)
    with pytest.raises(PlanError, match=r"before schedule \(first: F0\)"):
        verify_conflict_free(traj, np.array([-1.0, 1000.0]), 500.0)


def _least_solution(n, scheduled, rows):
    """Least R ≥ S with R_j − R_i ≥ w for every (i, j, w) in ``rows``; None if infeasible."""
    r = np.array(scheduled, dtype=float)
    for _ in range(n + 1):
        changed = False
        for i, j, w in rows:
            if r[j] < r[i] + w - 1e-9:
                r[j] = r[i] + w
                changed = True
        if not changed:
            return r
    return None


def _brute_force_optimum(traj, d):
    """Enumerate the allowed piece of every pair; each choice is a system of difference
    constraints whose least solution is its optimum."""
    n = len(traj)
    pairs = []
    for i, j in itertools.combinations(range(n), 2):
        lo, hi = leg_pair_offsets(traj, np.array([i]), np.array([j]), d)
        forbidden = merged_intervals(lo[0].ravel() - 1e-3, hi[0].ravel() + 1e-3)
        if forbidden:
            edges = [-np.inf] + [v for iv in forbidden for v in iv] + [np.inf]
            pieces = [(edges[2 * k], edges[2 * k + 1]) for k in range(len(forbidden) + 1)]
            pairs.append((i, j, pieces))
    best = np.inf
    for choice in itertools.product(*[p[2] for p in pairs]):
        rows = []
        for (i, j, _), (a, b) in zip(pairs, choice, strict=True):
            if np.isfinite(a):
                rows.append((i, j, a))  # R_j − R_i ≥ a
            if np.isfinite(b):
                rows.append((j, i, -b))  # R_i − R_j ≥ −b
        r = _least_solution(n, traj.scheduled_s, rows)
        if r is not None:
            best = min(best, float(np.sum(r - traj.scheduled_s)))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_the_optimal_plan_matches_brute_force_on_tiny_instances(seed):
    rng = np.random.default_rng(seed)
    routes = list(rng.choice(["WE", "SN"], size=4))
    traj = _traj(CROSS, routes, rng.uniform(30, 36, 4), np.sort(rng.uniform(0, 40, 4)))
    release, info = solve_conflict_free_milp(traj, 400.0, time_limit_s=30)
    verify_conflict_free(traj, release, 400.0)
    assert info["status"] == "optimal"
    total = float(np.sum(release - traj.scheduled_s))
    assert total == pytest.approx(_brute_force_optimum(traj, 400.0), abs=0.05)
    assert total <= float(np.sum(first_come_releases(traj, 400.0) - traj.scheduled_s)) + 1e-6


@st.composite
def _instances(draw):
    pts = draw(
        st.lists(
            st.tuples(st.integers(-4000, 4000), st.integers(-4000, 4000)),
            min_size=4,
            max_size=6,
            unique=True,
        )
    )
    names = [f"P{k}" for k in range(len(pts))]
    routes = {}
    for k in range(draw(st.integers(2, 3))):
        idx = draw(st.lists(st.sampled_from(range(len(pts))), min_size=2, max_size=3, unique=True))
        legs = [np.hypot(*np.subtract(pts[a], pts[b])) for a, b in itertools.pairwise(idx)]
        assume(min(legs) >= 300)
        routes[f"R{k}"] = [names[i] for i in idx]
    net = xy_network(dict(zip(names, pts, strict=True)), routes)
    n = draw(st.integers(2, 7))
    flights = [draw(st.sampled_from(sorted(routes))) for _ in range(n)]
    speeds = [draw(st.sampled_from([30.0, 33.0, 36.0])) for _ in range(n)]
    departures = sorted(draw(st.floats(0, 120)) for _ in range(n))
    return net, flights, speeds, departures


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_instances(), st.sampled_from([200.0, 320.0]), st.sampled_from(["online", "optimal"]))
def test_a_conflict_free_plan_flown_without_tactics_keeps_every_pair_d_apart(instance, d, planner):
    net, flights, speeds, departures = instance
    traj = _traj(net, flights, speeds, departures)
    if planner == "online":
        release = first_come_releases(traj, d)
    else:
        release, _ = solve_conflict_free_milp(traj, d, time_limit_s=1)
    verify_conflict_free(traj, release, d)
    schedule = Schedule(
        np.array([f"F{k}" for k in range(len(flights))], dtype=object),
        traj.route,
        traj.scheduled_s,
        traj.speed_mps,
    )
    config = SimConfig(lowc_m=d, nmac_m=100.0, mac_m=10.0, dt_s=0.5, decision_interval_s=0.5)
    result = Simulator(net, config).run([Episode(schedule, release)])
    events = result.events
    assert np.all(np.isfinite(result.state.arrive_s[0]))
    assert len(events["level"]) == 0, (
        "an encounter below D in a conflict-free plan",
        dict(events),
    )


def test_registered_planners_verify_and_the_paper_scenario_flies_clear():
    net = load_scenario("icm-paper-v1")
    schedule = generate_schedule(net, np.random.default_rng(3))
    options = StrategicOptions(min_distance_m=150.0, time_limit_s=2.0)
    online = make_planner("conflict-free-online", options)(schedule, net)
    optimal = make_planner("conflict-free", options)(schedule, net)
    s = schedule.scheduled_departure_s
    assert np.sum(optimal.release_s - s) <= np.sum(online.release_s - s) + 1e-6
    assert optimal.info["min_distance_m"] == 150.0
    result = Simulator(net, SimConfig()).run([Episode(schedule, online.release_s)])
    levels = np.asarray(result.events["level"])
    assert not np.isin(levels, [LEVELS.index("nmac"), LEVELS.index("mac")]).any()
    assert np.count_nonzero(levels == LEVELS.index("lowc")) > 0  # 150 m does not keep 500 m


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--min-distance", "0"], "--min-distance must be in (0, "),
        (["--min-distance", "-5"], "--min-distance must be in (0, "),
        (["--method", "milp", "--capacity", "3", "--min-distance", "200"], "does nothing"),
        (["--method", "conflict-free", "--capacity", "3"], "--capacity does nothing"),
        (["--method", "conflict-free-online", "--time-limit", "3"], "--time-limit does nothing"),
    ],
)
def test_bad_conflict_free_options_are_refused(extra, message, capsys):
    res = run_cli(["plan", *extra], capsys)
    assert res.code == 2, (extra, res.out, res.err)
    assert message in res.err and "Traceback" not in res.err


def test_plan_prints_the_distance_kept_and_the_optimal_plans_gap(capsys):
    res = run_cli(
        ["plan", "--method", "conflict-free", "--min-distance", "300", "--time-limit", "1"],
        capsys,
    )
    assert res.code == 0, res.err
    assert "nominal trajectories apart by" in res.out and "≥ 300 m" in res.out
    assert "optimality gap" in res.out


def test_plan_and_simulate_offer_the_conflict_free_methods(tmp_path, capsys):
    res = run_cli(["plan", "--method", "conflict-free-online", "--json"], capsys)
    assert res.code == 0, res.err
    assert '"min_distance_m": 500.0' in res.out
    out = tmp_path / "run"
    res = run_cli(
        ["simulate", "--strategic", "conflict-free-online", "--runs", "2", "--out", str(out)],
        capsys,
    )
    assert res.code == 0, res.err
    assert 'method = "conflict-free-online"' in (out / "experiment.toml").read_text()
    events = (out / "events.csv").read_text().splitlines()
    assert len(events) == 1, events[:3]  # the header: no pair came within 500 m

"""The sparse pair state (grid broad phase, open encounters only) and reused slots give the
same events, counts and flight outcomes as the dense all-pairs kernel with one slot per
flight."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from deconflict.airspace import load_scenario
from deconflict.experiments.montecarlo import (
    DemandSpec,
    MonteCarloSpec,
    build_episode,
    episode_seeds,
)
from deconflict.metrics.tables import event_table, flight_table
from deconflict.sim import SimConfig, Simulator
from deconflict.sim.broadphase import GRID_MIN_AIRBORNE
from deconflict.sim.config import ON_MAC_MODES
from tests.factories import episode, xy_network

H = 3000.0  # half-width of the test city [m]


def city():
    """Three east-west and three north-south lines flown both ways, and two kinked routes:
    head-on, crossing and merging traffic in a 6 km square."""
    wps: dict[str, tuple[float, float]] = {"C": (0.0, 0.0)}
    routes: dict[str, list[str]] = {}
    for k, c in enumerate((-600.0, 0.0, 600.0)):
        wps |= {f"W{k}": (-H, c), f"E{k}": (H, c), f"S{k}": (c, -H), f"N{k}": (c, H)}
        routes |= {
            f"WE{k}": [f"W{k}", f"E{k}"],
            f"EW{k}": [f"E{k}", f"W{k}"],
            f"SN{k}": [f"S{k}", f"N{k}"],
            f"NS{k}": [f"N{k}", f"S{k}"],
        }
    wps |= {"SW": (-H, -H), "NE": (H, H)}
    routes |= {"SWC": ["SW", "C", "N2"], "NEC": ["NE", "C", "W0"]}
    return xy_network(wps, routes)


NET = city()


def assert_same(a, b, network) -> None:
    """Identical event logs, sampled counts and flight tables, bit for bit."""
    for k in a.events:
        np.testing.assert_array_equal(a.events[k], b.events[k], err_msg=k)
    np.testing.assert_array_equal(a.samples_1s, b.samples_1s)
    np.testing.assert_array_equal(a.samples_decision, b.samples_decision)
    pd.testing.assert_frame_equal(flight_table(a, network), flight_table(b, network))
    pd.testing.assert_frame_equal(event_table(a), event_table(b))
    assert a.airborne_steps == b.airborne_steps


flights = st.lists(
    st.tuples(
        st.integers(0, len(NET.routes) - 1),
        st.floats(0.0, 90.0, allow_nan=False),
        st.floats(25.0, 36.0, allow_nan=False),
    ),
    min_size=2,
    max_size=140,
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(batch=st.lists(flights, min_size=1, max_size=2), on_mac=st.sampled_from(ON_MAC_MODES))
def test_sparse_broad_phase_gives_the_dense_events_on_random_traffic(batch, on_mac):
    ids = NET.route_ids
    eps = [
        episode(NET, [ids[r] for r, _, _ in fl], [t for _, t, _ in fl], [v for _, _, v in fl])
        for fl in batch
    ]
    cfg = SimConfig(on_mac=on_mac, max_duration_s=600.0)
    dense = Simulator(NET, cfg, pairs="dense").run(eps)
    assert_same(Simulator(NET, cfg, pairs="sparse").run(eps, reuse_slots=False), dense, NET)
    assert_same(Simulator(NET, cfg, pairs="sparse").run(eps, reuse_slots=True), dense, NET)


def test_grid_is_used_and_exact_with_many_aircraft_airborne():
    rng = np.random.default_rng(3)
    n = 240
    route = rng.integers(0, len(NET.routes), n)
    ep = episode(
        NET, [NET.route_ids[r] for r in route], rng.uniform(0, 60, n), rng.uniform(28, 36, n)
    )
    sim = Simulator(NET, pairs="sparse")
    run = sim.start([ep])
    most = 0
    while not run.done:
        run.step()
        most = max(most, int(run.paths.active.sum()))
    assert most >= 2 * GRID_MIN_AIRBORNE  # the grid, not the double loop, found the pairs
    sparse = run.finish()
    dense = Simulator(NET, pairs="dense").run([ep])
    assert len(dense.events["episode"]) > 100
    assert_same(sparse, dense, NET)
    assert_same(sim.run([ep], reuse_slots=True), dense, NET)


def test_icm_paper_events_are_bit_for_bit_the_dense_ones():
    net = load_scenario("icm-paper-v1")
    spec = MonteCarloSpec(network=net, demand=DemandSpec(interval_s=30.0), runs=8, seed=5)
    eps = [build_episode(spec, s) for s in episode_seeds(5, 8)]
    dense = Simulator(net, pairs="dense").run(eps)
    assert len(dense.events["episode"]) > 50
    assert_same(Simulator(net, pairs="sparse").run(eps, reuse_slots=False), dense, net)
    reused = Simulator(net, pairs="sparse").run(eps, reuse_slots=True)
    assert_same(reused, dense, net)
    assert reused.slots < dense.slots


def test_slot_reuse_with_an_arrival_and_a_departure_in_the_same_step():
    # F0 flies P->Q (3000 m at 30 m/s) and arrives at 100.3 s, in the step [100, 101) in
    # which F1 departs from Q the other way (100.6 s): both hold a slot in that step, and do
    # not meet (not airborne at a common time). F1 arrives at 200.6 s; F2 and F3 depart at
    # 210 s into the two freed slots and meet head-on: the event must name F2 and F3.
    net = xy_network({"P": (0.0, 0.0), "Q": (3000.0, 0.0)}, {"PQ": ["P", "Q"], "QP": ["Q", "P"]})
    ep = episode(net, ["PQ", "QP", "PQ", "QP"], [0.3, 100.6, 210.0, 210.0], [30.0] * 4)
    reused = Simulator(net, pairs="sparse").run([ep], reuse_slots=True)
    dense = Simulator(net, pairs="dense").run([ep])
    assert reused.slots == 2 and dense.slots == 4
    assert_same(reused, dense, net)
    table = flight_table(reused, net).set_index("flight_id")
    assert table.loc["F0", "arrival_s"] == pytest.approx(100.3)
    assert table.loc["F1", "departure_s"] == pytest.approx(100.6)
    assert table.loc["F1", "arrival_s"] == pytest.approx(200.6)
    assert table.loc["F2", "departure_s"] == pytest.approx(210.0)
    assert table.loc[["F2", "F3"], "collision_s"].tolist() == pytest.approx([260.0, 260.0])
    assert not table.loc[["F0", "F1"], "collided"].any()
    events = event_table(reused)
    assert set(zip(events["flight_a"], events["flight_b"], strict=True)) == {("F2", "F3")}
    assert set(events["level"]) == {"lowc", "nmac", "mac"}

"""ETA-uncertainty model and robust conflict-free plans: buffers from the learnt errors, and a
robust plan never breaks the deterministic constraint it strengthens."""

from __future__ import annotations

import json
import math
from statistics import NormalDist

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from deconflict.airspace import load_scenario
from deconflict.errors import InputError
from deconflict.strategic.conflictfree import (
    first_come_releases,
    solve_conflict_free_milp,
    verify_buffered,
    verify_conflict_free,
)
from deconflict.strategic.eta_model import EtaModel, PairBuffers, network_hash
from deconflict.strategic.pairs import leg_pair_offsets, min_distances, overlapping_pairs
from tests.factories import xy_network
from tests.strategic.test_conflict_free import CROSS, _instances, _traj

PROVENANCE = {
    "network": "icm-paper-v1",
    "network_hash": network_hash(load_scenario("icm-paper-v1")),
    "tactical": "none",
    "uncertainty": {
        "departure": "normal",
        "departure_mean_s": 0.0,
        "departure_sd_s": 15.0,
        "speed_factor_sd": 0.03,
    },
}


def _normal_model(sd_s: float = 10.0, growth: float = 0.0, seed: int = 0) -> EtaModel:
    """Errors N(0, sd + growth·τ) at τ uniform in [0, 300) s, 60 000 of them."""
    rng = np.random.default_rng(seed)
    tau = rng.uniform(0, 300, 60_000)
    return EtaModel.fit(tau, rng.normal(0, sd_s + growth * tau), PROVENANCE, bin_s=60.0)


def test_the_pair_buffer_of_normal_errors_is_the_quantile_of_their_difference():
    # |e_j − e_i| of two independent N(0, σ) is half-normal with scale σ√2
    model = _normal_model(10.0)
    for q in (0.5, 0.8, 0.95):
        expected = 10.0 * math.sqrt(2) * NormalDist().inv_cdf((1 + q) / 2)
        table = model.pair_buffer_table(q)
        assert table.shape == (5, 5)
        np.testing.assert_allclose(table, expected, rtol=0.05)


def test_buffers_grow_with_time_since_release_and_with_the_quantile():
    model = _normal_model(5.0, growth=0.1)
    table = model.pair_buffer_table(0.9)
    assert np.all(np.diff(np.diag(table)) > 0)
    assert np.all(model.pair_buffer_table(0.95) > table)
    buffers = model.pair_buffers(0.9)
    assert buffers(np.array([10.0]), np.array([1e6]))[0] == pytest.approx(table[0, -1])


def test_a_model_file_reads_back_equal(tmp_path):
    model = _normal_model(8.0, growth=0.05)
    path = tmp_path / "eta.json"
    model.save(path)
    again = EtaModel.load(path)
    assert again.bin_s == model.bin_s
    assert again.samples == model.samples
    assert again.provenance == model.provenance
    np.testing.assert_allclose(again.quantiles_s, model.quantiles_s)


@pytest.mark.parametrize(
    "damage, field",
    [
        (lambda d: d.update(format="other"), "'format'"),
        (lambda d: d.update(bin_s=-1), "'bin_s'"),
        (lambda d: d["quantiles_s"][1].reverse(), "'quantiles_s' bin 1"),
        (lambda d: d["quantiles_s"][0].__setitem__(3, float("nan")), "'quantiles_s' bin 0"),
        (lambda d: d.update(samples=[1]), "'samples'"),
        (lambda d: d["provenance"].pop("tactical"), "'provenance'"),
    ],
)
def test_a_bad_model_file_is_an_input_error_naming_the_field(damage, field, tmp_path):
    path = tmp_path / "eta.json"
    _normal_model().save(path)
    data = json.loads(path.read_text())
    damage(data)
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=field):
        EtaModel.load(path)


def test_a_missing_model_file_says_how_to_make_one(tmp_path):
    with pytest.raises(InputError, match="deconflict eta-model"):
        EtaModel.load(tmp_path / "nope.json")


def test_a_model_from_another_network_tactic_or_uncertainty_is_refused_naming_both():
    model = _normal_model()
    paper = load_scenario("icm-paper-v1")
    model.check_matches("m.json", paper, "none", PROVENANCE["uncertainty"])  # the same: fine
    with pytest.raises(InputError, match=r"learnt on network 'icm-paper-v1'.*flies 'test'"):
        model.check_matches("m.json", CROSS)
    moved = xy_network({"W": (0, 0), "E": (6000, 0)}, {"WE": ["W", "E"]}, name="icm-paper-v1")
    with pytest.raises(InputError, match=r"geometry [0-9a-f]{16}\), but this run flies 'icm"):
        model.check_matches("m.json", moved)  # same name, other geometry
    with pytest.raises(InputError, match=r"tactical method 'none'.*uses 'rule'"):
        model.check_matches("m.json", paper, "rule")
    other = {**PROVENANCE["uncertainty"], "departure_sd_s": 30.0}
    with pytest.raises(InputError, match=r"normal\(0, 15 s\).*normal\(0, 30 s\)"):
        model.check_matches("m.json", paper, "none", other)


def test_a_buffer_widens_every_forbidden_interval_by_itself():
    traj = _traj(CROSS, ["WE", "SN"], [33.0, 36.0])
    buffer = PairBuffers(_normal_model(), 0.9, np.full((5, 5), 7.5))
    lo, hi = leg_pair_offsets(traj, np.array([0]), np.array([1]), 300.0)
    blo, bhi = leg_pair_offsets(traj, np.array([0]), np.array([1]), 300.0, buffer)
    np.testing.assert_allclose(blo, lo - 7.5)
    np.testing.assert_allclose(bhi, hi + 7.5)


def _check_robust(traj, release, d, buffer) -> None:
    """The deterministic constraints, checked without the planners' own code paths."""
    assert np.all(release >= traj.scheduled_s - 1e-6)
    verify_conflict_free(traj, release, d)
    i, j = overlapping_pairs(traj, release)
    if i.size:
        assert np.min(min_distances(traj, release, i, j)) >= d - 1e-6
    verify_buffered(traj, release, d, buffer)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    _instances(),
    st.sampled_from([150.0, 320.0]),
    st.sampled_from(["online", "optimal"]),
    st.floats(0.5, 0.99),
    st.floats(0.0, 0.2),
)
def test_a_robust_plan_never_violates_the_deterministic_constraints_it_strengthens(
    instance, d, planner, q, growth
):
    net, flights, speeds, departures = instance
    traj = _traj(net, flights, speeds, departures)
    buffer = _normal_model(4.0, growth).pair_buffers(q)
    if planner == "online":
        release = first_come_releases(traj, d, buffer=buffer)
    else:
        release, _ = solve_conflict_free_milp(traj, d, time_limit_s=1, buffer=buffer)
    _check_robust(traj, release, d, buffer)
    # the nominal plan does not delay more than the robust one in total (first come, first
    # served: a superset of forbidden offsets can only push each admission later)
    if planner == "online":
        nominal = first_come_releases(traj, d)
        assert np.sum(nominal) <= np.sum(release) + 1e-6


def test_the_registered_robust_planners_keep_d_on_the_paper_network(tmp_path):
    from deconflict.demand import generate_schedule
    from deconflict.strategic import StrategicOptions, make_planner
    from deconflict.strategic.pairs import Trajectories

    net = load_scenario("icm-paper-v1")
    path = tmp_path / "eta.json"
    _normal_model(10.0).save(path)
    schedule = generate_schedule(net, np.random.default_rng(4))
    traj = Trajectories.of(schedule, net)
    plain = make_planner("conflict-free-online", StrategicOptions(min_distance_m=150.0))
    nominal = plain(schedule, net).release_s
    for method in ("conflict-free-online", "conflict-free"):
        options = StrategicOptions(
            min_distance_m=150.0, eta_model=str(path), robust_quantile=0.9, time_limit_s=2.0
        )
        plan = make_planner(method, options)(schedule, net)
        assert plan.info["robust_quantile"] == 0.9
        _check_robust(traj, plan.release_s, 150.0, _normal_model(10.0).pair_buffers(0.9))
        assert np.sum(plan.release_s) > np.sum(nominal)  # the buffers cost delay here

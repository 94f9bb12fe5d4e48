"""``--reward nmac_interval``: the NMAC penalty of a pass inside 150 m between two decision
instants, which the paper's instant-distance reward never sees."""

from __future__ import annotations

import numpy as np
import pytest

from deconflict.errors import InputError
from deconflict.rl.env import DeconflictParallelEnv
from deconflict.rl.inputs import nearest_airborne_m
from deconflict.rl.mdp import DecisionProcess, interval_passes, nominal_time_s
from deconflict.rl.observations import Scales
from deconflict.rl.rewards import RewardWeights, reward_terms
from deconflict.rl.train import TrainConfig
from deconflict.sim import SimConfig, Simulator
from deconflict.sim.separation import LEVELS
from deconflict.tactical.detection import IntruderDetector
from tests.factories import episode, xy_network
from tests.rl.constant_policy import constant_rollout, env_returns

V = 30.0  # both flights' speed [m/s]
GAP_S = 5.657  # crossing times apart: closest approach V * GAP_S / sqrt(2) = 120 m


def crossing():
    """Two perpendicular routes through X, each 3 km before it; two flights at V that pass X
    GAP_S apart, centred on t = 152.5 s: inside 150 m from about 150.4 s to 154.6 s, between
    the decision instants 150 and 155, and 120 m apart at the closest."""
    net = xy_network(
        {
            "W": (-3000.0, 0.0),
            "X": (0.0, 0.0),
            "E": (3000.0, 0.0),
            "S": (0.0, -3000.0),
            "N": (0.0, 3000.0),
        },
        {"H": ["W", "X", "E"], "V": ["S", "X", "N"]},
    )
    mid = 152.5
    departures = [mid - GAP_S / 2 - 3000.0 / V, mid + GAP_S / 2 - 3000.0 / V]
    return net, episode(net, ["H", "V"], departures, [V, V])


@pytest.mark.parametrize("pairs", ["dense", "sparse"])
def test_the_batch_reports_an_nmac_that_ended_between_two_decisions(pairs):
    net, ep = crossing()
    batch = Simulator(net, SimConfig(on_mac="continue"), pairs=pairs).start([ep])
    seen = {}
    while not batch.done:
        if batch.at_decision:
            ended = batch.ended_encounters(LEVELS.index("nmac"))
            nearest = nearest_airborne_m(batch.state)
            seen[batch.t_s] = (ended[0].tolist(), float(nearest[0].min()))
        batch.step()
    reported = [t for t, (ended, _) in seen.items() if any(ended)]
    assert reported == [155.0]
    assert seen[155.0][0] == [True, True]
    # the instant distance never comes inside 150 m: the paper's reward charges nothing
    assert min(d for _, d in seen.values()) > 150.0
    events = batch.finish().events
    nmac = events["level"] == LEVELS.index("nmac")
    assert nmac.sum() == 1
    assert 119.0 < float(events["min_distance_m"][nmac][0]) < 121.0


def _charged(weights: RewardWeights) -> dict[float, list[float]]:
    """The NMAC term of each decision's outcome when both crossing flights hold speed."""
    net, ep = crossing()
    batch = Simulator(net, SimConfig(on_mac="continue")).start([ep])
    scales = Scales.of(3000.0, 1500.0, 150.0, net.aircraft)
    process = DecisionProcess(
        IntruderDetector(net, "all", 1500.0, 4),
        scales,
        net.aircraft,
        weights,
        nominal_time_s(Simulator(net, SimConfig()).routes, batch.state),
    )
    out = {}
    while not batch.done:
        if batch.at_decision:
            decision = process.observe(batch.t_s, batch.state, interval_passes(batch, weights))
            out[batch.t_s] = decision.outcome.terms["safety_nmac"][0].tolist()
            hold = np.ones(batch.state.shape, dtype=np.int64)
            batch.apply(process.act(hold, decision.due, batch.state).controls)
        batch.step()
    return out


def test_the_interval_reward_charges_the_pass_the_instant_reward_misses():
    instant = _charged(RewardWeights())
    interval = _charged(RewardWeights(nmac_interval=True))
    assert all(v == [0.0, 0.0] for v in instant.values())
    assert interval[155.0] == [-1.0, -1.0]
    assert all(v == [0.0, 0.0] for t, v in interval.items() if t != 155.0)


def test_reward_terms_charge_a_passed_agent_once_and_no_band_penalty():
    w = RewardWeights(nmac_interval=True)
    nearest = np.array([100.0, 300.0, 300.0, np.inf])
    passed = np.array([True, True, False, False])
    no = np.zeros(4, dtype=bool)
    terms = reward_terms(nearest, no, no, w, None, passed)
    assert terms["safety_nmac"].tolist() == [-1.0, -1.0, 0.0, 0.0]
    assert terms["safety_lowc"][1] == 0.0 and terms["safety_lowc"][2] < 0.0


def test_env_and_training_hook_agree_with_the_interval_reward():
    # The hook of training and the PettingZoo env charge the same interval NMACs: everyone
    # holds its speed on a busy no-DCB episode, the returns match flight by flight.
    weights = RewardWeights(nmac_interval=True)
    env = DeconflictParallelEnv(reward=weights, retire_overtime=True)
    returns, _ = env_returns(env, seed=4, action=1)
    rolls = {
        w.nmac_interval: constant_rollout(TrainConfig(capacity=None, reward=w), env.episode, 1)
        for w in (weights, RewardWeights())
    }
    names = env.possible_agents
    np.testing.assert_allclose(
        rolls[True].rewards.sum(axis=0), [returns[a] for a in names], rtol=1e-12
    )
    # the interval charges at least every instant NMAC, and here some passes besides
    assert rolls[True].terms["safety_nmac"] < rolls[False].terms["safety_nmac"]


def test_interval_reward_config_round_trip_and_threshold():
    cfg = TrainConfig(reward=RewardWeights(nmac_interval=True))
    assert TrainConfig.from_json(cfg.to_json()).reward.nmac_interval is True
    assert "nmac_interval" not in TrainConfig().to_json()["reward"]  # old runs read as before
    with pytest.raises(InputError, match="leave --reward nmac_m at 150"):
        TrainConfig(reward=RewardWeights(nmac_interval=True, nmac_m=200.0))
    with pytest.raises(InputError, match="leave --reward nmac_m at 150"):
        DeconflictParallelEnv(reward=RewardWeights(nmac_interval=True, nmac_m=120.0))
    with pytest.raises(InputError, match="true or false"):
        RewardWeights(nmac_interval="yes")  # type: ignore[arg-type]

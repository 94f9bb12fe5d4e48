"""The compiled policy inputs are the numpy definitions' numbers, bit for bit: features of
:func:`~deconflict.rl.observations.build_features` on the tactical observation, nearest
neighbours of :func:`~deconflict.rl.mdp.nearest_airborne_m`, and the learned policy's hook
flies what :class:`~deconflict.tactical.policy.PolicyHook` flew."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from deconflict.metrics import flight_table
from deconflict.rl.inference import shipped_model_path
from deconflict.rl.inputs import InputBuilder, NumpyInputs, nearest_airborne_m
from deconflict.rl.mdp import DecisionProcess, nominal_time_s
from deconflict.rl.model import MarlHook, MarlPolicy, load_model
from deconflict.rl.observations import build_features
from deconflict.rl.train import RolloutRunner, TrainConfig, build_pool
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import Advisory, PolicyHook, observe


def _runner(scenario: str, detection: str) -> RolloutRunner:
    return RolloutRunner(TrainConfig(scenario=scenario, capacity=None, detection=detection))


@pytest.mark.parametrize(
    ("scenario", "detection", "k_max"),
    [
        ("icm-paper-v1", "forward", 8),
        ("icm-paper-v1", "all", 3),
        ("merges-v1", "all", None),
        ("crossings-v1", "forward", 8),
    ],
)
def test_inputs_are_the_numpy_definitions_at_every_decision(scenario, detection, k_max):
    """Two high-demand days flown with random actions: at every decision instant the compiled
    features of every airborne aircraft equal build_features on the observation of every
    slot, zeros elsewhere (and NumpyInputs', on the airborne packed), and the nearest-neighbour
    distances equal the reference's."""
    runner = _runner(scenario, detection)
    detector = IntruderDetector(runner.network, detection, runner.cfg.range_m, k_max)
    scales = runner.spec.scales
    build = InputBuilder(detector, scales)
    batch = runner.simulator.start(build_pool(runner.network, runner.cfg, seed=3, size=2))
    process = DecisionProcess(
        detector,
        scales,
        runner.network.aircraft,
        runner.cfg.reward,
        nominal_time_s(runner.simulator.routes, batch.state),
    )
    rng = np.random.default_rng(3)
    seen = 0
    while not batch.done:
        if batch.at_decision:
            state = batch.state
            inputs = build(state)
            want = build_features(observe(batch.t_s, state, detector.routes, detector), scales)
            got = inputs.unpacked()
            air = state.airborne
            pairs = zip(dataclasses.astuple(got), dataclasses.astuple(want), strict=True)
            for g, w in pairs:
                assert g.shape == w.shape and g.dtype == w.dtype
                np.testing.assert_array_equal(g[air], w[air])
                assert not g[~air].any()
            np.testing.assert_array_equal(inputs.nearest_m, nearest_airborne_m(state))
            numpy = NumpyInputs(detector, scales)(state)
            for g, w in zip(
                dataclasses.astuple(inputs.features),
                dataclasses.astuple(numpy.features),
                strict=True,
            ):
                np.testing.assert_array_equal(g, w)
            seen += int(inputs.features.mask.sum())
            action = process.act(rng.integers(0, 3, state.shape), state.airborne, state)
            batch.apply(action.controls)
        batch.step()
    assert seen > 1000  # the days had traffic to observe


def test_due_features_are_those_of_the_agents_not_retired():
    """With a maximum flying time of 1.05 x nominal and slowing actions, flights retire while
    airborne: the network's batch is then the due rows of every slot's features."""
    runner = _runner("icm-paper-v1", "forward")
    weights = dataclasses.replace(runner.cfg.reward, max_time_factor=1.05)
    batch = runner.simulator.start(build_pool(runner.network, runner.cfg, seed=4, size=1))
    process = DecisionProcess(
        runner.detector,
        runner.spec.scales,
        runner.network.aircraft,
        weights,
        nominal_time_s(runner.simulator.routes, batch.state),
    )
    retired = 0
    while not batch.done:
        if batch.at_decision:
            decision = process.observe(batch.t_s, batch.state)
            due, full = decision.due, decision.features
            got = decision.due_features()
            np.testing.assert_array_equal(got.own, full.own[due])
            np.testing.assert_array_equal(got.intruders, full.intruders[due])
            np.testing.assert_array_equal(got.mask, full.mask[due])
            retired += int((batch.state.airborne & ~due).sum())
            slow = np.zeros(batch.state.shape, dtype=np.int64)
            batch.apply(process.act(slow, due, batch.state).controls)
        batch.step()
    assert retired > 0


@pytest.mark.parametrize("sample", [False, True])
def test_marl_hook_flies_what_the_policy_hook_flew(sample):
    """The shipped policy, greedy and sampling, flies the same days through MarlHook and
    through PolicyHook with MarlPolicy: the same flights, to the last second and metre."""
    runner = _runner("icm-paper-v1", "forward")
    net, spec, _ = load_model(shipped_model_path())
    pool = build_pool(runner.network, runner.cfg, seed=5, size=2)
    tables = []
    for hook_type in (PolicyHook, MarlHook):
        gen = torch.Generator().manual_seed(6)
        policy = MarlPolicy(net, spec, sample=sample, generator=gen)
        hook = hook_type(policy, runner.detector, runner.network.aircraft, "max")
        result = runner.simulator.run(pool, [hook])
        tables.append(flight_table(result, runner.network))
    unadvised = flight_table(runner.simulator.run(pool, []), runner.network)
    assert not tables[0].equals(unadvised)  # the advisories did something
    assert tables[0].equals(tables[1])


def test_marl_hook_decide_is_what_the_hook_flies():
    """``MarlHook.decide`` is the one place the advisories come from: a subclass that holds
    every aircraft flies the unadvised days, one that overrides nothing flies MarlHook's, and
    decide gets one advisory per airborne aircraft."""
    runner = _runner("icm-paper-v1", "forward")
    net, spec, _ = load_model(shipped_model_path())
    pool = build_pool(runner.network, runner.cfg, seed=5, size=2)
    sizes = []

    class Holding(MarlHook):
        def decide(self, state):
            greedy = super().decide(state)
            sizes.append((greedy.shape, int(state.airborne.sum())))
            return np.full(greedy.shape, Advisory.HOLD, dtype=np.int8)

    def fly(hook_type):
        hook = hook_type(MarlPolicy(net, spec), runner.detector, runner.network.aircraft, "max")
        return flight_table(runner.simulator.run(pool, [hook]), runner.network)

    unadvised = flight_table(runner.simulator.run(pool, []), runner.network)
    assert fly(Holding).equals(unadvised)
    assert sizes and all(shape == (n,) for shape, n in sizes)
    assert not fly(MarlHook).equals(unadvised)

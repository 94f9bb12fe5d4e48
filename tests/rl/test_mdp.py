"""One decision problem: the simulator, the trainer's hook and the PettingZoo env agree on it,
the env is seeded by ``reset(seed=...)``, and an external PPO loop can learn through it."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import pytest
import torch

from deconflict.rl.env import STATE_FEATURES, DeconflictParallelEnv
from deconflict.rl.mdp import DecisionProcess, nominal_time_s
from deconflict.rl.network import AttentionActorCritic, NetworkConfig
from deconflict.rl.ppo import Batch, PPOConfig, compute_gae, ppo_update
from deconflict.rl.rewards import RewardWeights
from deconflict.rl.train import RolloutRunner, TrainConfig, build_pool
from tests.rl.constant_policy import constant_rollout, env_returns


@pytest.fixture(autouse=True)
def one_torch_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def decision_process(runner: RolloutRunner, state) -> DecisionProcess:
    """The decision problem of a batch started by ``runner``'s simulator, with its reward."""
    return DecisionProcess(
        runner.detector,
        runner.spec.scales,
        runner.network.aircraft,
        runner.cfg.reward,
        nominal_time_s(runner.simulator.routes, state),
    )


def test_changed_commands_are_the_simulators_alerts():
    # Random actions: every command the process reports as changed is one simulator alert,
    # and the next outcome charges exactly those the action penalty.
    runner = RolloutRunner(TrainConfig(capacity=None, pool_size=2))
    pool = build_pool(runner.network, runner.cfg, seed=0, size=2)
    batch = runner.simulator.start(pool)
    w = runner.cfg.reward
    process = decision_process(runner, batch.state)
    rng = np.random.default_rng(0)
    changed = np.zeros(batch.state.shape, dtype=np.int64)
    last = np.zeros(batch.state.shape, dtype=bool)
    while not batch.done:
        if batch.at_decision:
            decision = process.observe(batch.t_s, batch.state)
            np.testing.assert_array_equal(
                decision.outcome.terms["action"], -w.action_penalty * last
            )
            action = process.act(rng.integers(0, 3, batch.state.shape), decision.due, batch.state)
            batch.apply(action.controls)
            changed += action.changed
            last = action.changed
        batch.step()
    assert changed.sum() > 100
    np.testing.assert_array_equal(changed, batch.state.alerts)


@pytest.mark.parametrize("retire", [True, False])
def test_env_and_training_hook_fly_the_same_mdp(retire):
    # Everyone slows down and T = 1.2 × nominal: speed changes, delay and over-time terms.
    weights = RewardWeights(max_time_factor=1.2)
    env = DeconflictParallelEnv(reward=weights, retire_overtime=retire)
    returns, decisions = env_returns(env, seed=4, action=0)
    cfg = TrainConfig(capacity=None, reward=weights, retire_overtime=retire)
    roll = constant_rollout(cfg, env.episode, action=0)  # always −Δv
    names = env.possible_agents
    assert roll.terms["time_over"] < 0 and roll.terms["action"] < 0  # T passes, speeds change
    assert roll.valid.sum(axis=0).tolist() == [decisions[a] for a in names]
    np.testing.assert_allclose(roll.rewards.sum(axis=0), [returns[a] for a in names], rtol=1e-12)
    assert roll.dones.sum(axis=0).tolist() == [1.0] * len(names)


def _play(env: DeconflictParallelEnv, seed: int) -> list:
    """Observations, rewards, ends and global state of one episode of seeded random actions."""
    rng = np.random.default_rng(99)
    obs, _ = env.reset(seed=seed)
    trace = [(obs, env.state())]
    while env.agents:
        out = env.step({a: int(rng.integers(0, 3)) for a in env.agents})
        trace.append((*out[:4], env.state()))
    return trace


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(np.array_equal(a, b))


def test_reset_seed_gives_the_same_episode_and_state_is_the_global_state():
    env = DeconflictParallelEnv(flights_per_route=3)
    first = _play(env, seed=7)
    env.reset()  # the stream moves on; a seeded reset starts it again
    assert _same(_play(env, seed=7), first)
    assert _same(_play(DeconflictParallelEnv(flights_per_route=3), seed=7), first)
    assert not _same(_play(env, seed=8), first)
    obs, _ = env.reset(seed=7)
    state = env.state()
    assert state.shape == env.state_space.shape == (len(env.possible_agents), len(STATE_FEATURES))
    assert env.state_space.contains(state)
    col = {name: k for k, name in enumerate(STATE_FEATURES)}
    airborne = [env.possible_agents[k] for k in np.flatnonzero(state[:, col["airborne"]])]
    assert airborne == env.agents and len(airborne) > 0
    assert np.all(state[:, [col["waiting"], col["airborne"], col["arrived"]]].sum(axis=1) == 1)
    for name in env.agents:  # the airborne rows carry the agent's own observation
        own = state[env.possible_agents.index(name), : col["x"]]
        np.testing.assert_array_equal(own, obs[name]["own"])


class Sample(NamedTuple):
    """One agent-decision of the external loop."""

    own: torch.Tensor
    intruders: torch.Tensor
    mask: torch.Tensor
    action: torch.Tensor
    logprob: torch.Tensor
    value: float
    reward: float
    done: float


def _collect(env: DeconflictParallelEnv, net, gen, cfg: PPOConfig, seeds) -> tuple[Batch, float]:
    """An external trainer's rollout through the env API only: per-agent trajectories, GAE,
    one PPO batch; and the mean probability the policy gave to holding."""
    trajs: list[list[Sample]] = []
    hold = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        running: dict[str, list[Sample]] = {}
        while env.agents:
            names = list(env.agents)
            own, intr, mask = (
                torch.from_numpy(np.stack([obs[a][key] for a in names]))
                for key in ("own", "intruders", "mask")
            )
            with torch.no_grad():
                logits, value = net(own, intr, mask.bool())
                probs = torch.softmax(logits, -1)
                action = torch.multinomial(probs, 1, generator=gen)[:, 0]
            hold.append(probs[:, 1])
            logp = torch.log(probs.gather(1, action[:, None])[:, 0])
            obs, rew, term, trunc, _ = env.step(dict(zip(names, action.tolist(), strict=True)))
            for k, name in enumerate(names):
                done = term[name] or trunc[name]
                sample = Sample(
                    own[k], intr[k], mask[k].bool(), action[k], logp[k], float(value[k]),
                    rew[name], float(done),
                )  # fmt: skip
                running.setdefault(name, []).append(sample)
                if done:
                    trajs.append(running.pop(name))
    # Dense (steps, trajectories) arrays for GAE; samples flattened trajectory by trajectory.
    steps = max(len(t) for t in trajs)
    dense = {k: np.zeros((steps, len(trajs))) for k in ("reward", "value", "done")}
    valid = np.zeros((steps, len(trajs)), dtype=bool)
    for j, traj in enumerate(trajs):
        valid[: len(traj), j] = True
        for key, arr in dense.items():
            arr[: len(traj), j] = [getattr(s, key) for s in traj]
    adv, ret = compute_gae(
        dense["reward"], dense["value"], dense["done"], np.zeros(len(trajs)), cfg.gamma,
        cfg.gae_lambda,
    )  # fmt: skip
    flat = [s for traj in trajs for s in traj]

    def column(x: np.ndarray) -> torch.Tensor:  # the same trajectory-major order as ``flat``
        return torch.from_numpy(x.T[valid.T]).float()

    batch = Batch(
        own=torch.stack([s.own for s in flat]),
        intruders=torch.stack([s.intruders for s in flat]),
        mask=torch.stack([s.mask for s in flat]),
        actions=torch.stack([s.action for s in flat]),
        logprobs=torch.stack([s.logprob for s in flat]),
        advantages=column(adv),
        returns=column(ret),
        values=column(dense["value"]),
    )
    return batch, float(torch.cat(hold).mean())


def test_an_external_ppo_loop_learns_through_the_env():
    # Only a changed speed is penalised: a few PPO updates must teach the policy to hold.
    nothing = RewardWeights(
        nmac_penalty=0.0, alpha=0.0, step_penalty=0.0, overtime_penalty=0.0, delay_penalty=0.0
    )
    env = DeconflictParallelEnv(
        flights_per_route=2, reward=dataclasses.replace(nothing, action_penalty=1.0)
    )
    space = env.observation_space(env.possible_agents[0])
    torch.manual_seed(0)
    net = AttentionActorCritic(
        NetworkConfig(space["own"].shape[0], space["intruders"].shape[1], width=32)
    )
    optimizer = torch.optim.Adam(net.parameters(), lr=3e-3)
    gen = torch.Generator().manual_seed(0)
    cfg = PPOConfig(gamma=0.5, minibatch_size=256, target_kl=None)
    held = []  # P(hold) of the policy that flew each update's episodes
    for update in range(5):
        batch, p_hold = _collect(env, net, gen, cfg, seeds=[2 * update, 2 * update + 1])
        held.append(p_hold)
        stats = ppo_update(net, optimizer, batch, cfg, gen)
        assert np.isfinite(list(stats.values())).all()
    assert held[0] == pytest.approx(1 / 3, abs=0.05)  # an untrained policy is uniform
    assert held == sorted(held) and held[-1] > 0.8, held

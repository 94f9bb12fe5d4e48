"""One action for every aircraft, flown through the PettingZoo env and through the trainer's
rollout hook: the two ways of driving the one decision problem."""

from __future__ import annotations

from typing import Any

import torch

from deconflict.rl.env import DeconflictParallelEnv
from deconflict.rl.network import AttentionActorCritic
from deconflict.rl.train import RolloutRunner, TrainConfig


def env_returns(
    env: DeconflictParallelEnv, seed: int, action: int
) -> tuple[dict[str, float], dict[str, int]]:
    """(return, decisions) of every flight of the env's episode ``reset(seed)`` when every
    agent takes ``action`` at every decision."""
    env.reset(seed=seed)
    returns: dict[str, float] = {}
    decisions: dict[str, int] = {}
    while env.agents:
        acting = list(env.agents)
        _, rew, _, _, _ = env.step(dict.fromkeys(acting, action))
        for name in acting:
            returns[name] = returns.get(name, 0.0) + rew[name]
            decisions[name] = decisions.get(name, 0) + 1
    return returns, decisions


def constant_rollout(cfg: TrainConfig, episode: Any, action: int) -> Any:
    """The trainer's rollout of ``episode`` with a policy that always samples ``action``."""
    runner = RolloutRunner(cfg)
    net = AttentionActorCritic(runner.spec.network)
    bias = torch.full((3,), -1e4)
    bias[action] = 0.0
    with torch.no_grad():
        net.policy_head.weight.zero_()
        net.policy_head.bias.copy_(bias)
    roll, _ = runner.run(net, [episode], torch.Generator().manual_seed(0))
    return roll

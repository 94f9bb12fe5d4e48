"""Rollout collection through the real simulator: a decision hook that samples the shared
policy for every airborne aircraft of a batch, and the dense buffers PPO learns from.

Samples are stored densely per decision instant over all slots of the batch,
shape (decisions, batch · n_max), with a ``valid`` mask: each agent's decisions
are consecutive, so GAE runs over the arrays without per-agent Python loops.
Observations, actions and rewards are those of the decision problem
(:class:`~deconflict.rl.mdp.DecisionProcess`): the reward of the action taken at
decision d is measured at decision d + 1 (or when the batch ends).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from deconflict.rl.mdp import DecisionProcess, Outcome
from deconflict.rl.network import AttentionActorCritic
from deconflict.rl.rewards import REWARD_TERMS
from deconflict.sim.state import Controls, TrafficState


@dataclass
class Rollout:
    """Dense rollout of one batch; arrays (decisions, slots) unless noted."""

    own: np.ndarray
    """Ownship features of valid samples, (samples, own_features)."""
    intruders: np.ndarray
    """Intruder features of valid samples, (samples, k_max, intruder_features)."""
    mask: np.ndarray
    """Intruder mask of valid samples, (samples, k_max)."""
    actions: np.ndarray
    """Actions of valid samples, (samples,)."""
    logprobs: np.ndarray
    """log π(a|s) of valid samples, (samples,)."""
    valid: np.ndarray
    """A sample exists at (decision, slot) [bool]."""
    values: np.ndarray
    """V(s), 0 where invalid."""
    rewards: np.ndarray
    """Total reward, 0 where invalid."""
    dones: np.ndarray
    """The agent's trajectory ends after this decision [0/1]."""
    terms: dict[str, float]
    """Sum of every reward term over the batch."""
    agents: int
    """Agents (flights) that acted."""


class TrainingHook:
    """Samples the shared policy at every decision instant and records what PPO needs."""

    def __init__(
        self, net: AttentionActorCritic, process: DecisionProcess, generator: torch.Generator
    ) -> None:
        """Args: ``process`` is the decision problem of the batch (its observations, actions
        and rewards); ``generator`` draws the sampled actions."""
        self.net, self.process, self.generator = net, process, generator
        m = process.changed.size
        self.prev_valid = np.zeros(m, dtype=bool)
        self._cols: dict[str, list[np.ndarray]] = {
            k: [] for k in ("valid", "values", "rewards", "dones")
        }
        self._samples: dict[str, list[np.ndarray]] = {
            k: [] for k in ("own", "intruders", "mask", "actions", "logprobs")
        }
        self.terms = dict.fromkeys(REWARD_TERMS, 0.0)
        self.acted = np.zeros(m, dtype=bool)

    def __call__(
        self, t_s: float, state: TrafficState, passed: np.ndarray | None = None
    ) -> Controls:
        """The decision at ``t_s`` (``passed``: see :meth:`DecisionProcess.observe`)."""
        decision = self.process.observe(t_s, state, passed)
        self._close_previous(decision.outcome)
        valid = decision.due.reshape(-1)
        values = np.zeros(valid.size)
        actions_full = np.full(valid.size, 1, dtype=np.int64)
        if valid.any():
            feats = decision.due_features()
            own, intr, mask = feats.own, feats.intruders, feats.mask
            with torch.no_grad():
                logits, value = self.net(
                    torch.from_numpy(own), torch.from_numpy(intr), torch.from_numpy(mask)
                )
                probs = torch.softmax(logits, -1)
                action = torch.multinomial(probs, 1, generator=self.generator)[:, 0]
                logp = torch.log(probs.gather(1, action[:, None])[:, 0] + 1e-12)
            actions_full[valid] = action.numpy()
            values[valid] = value.numpy()
            for key, arr in (
                ("own", own),
                ("intruders", intr),
                ("mask", mask),
                ("actions", action.numpy()),
                ("logprobs", logp.numpy()),
            ):
                self._samples[key].append(arr)
        self._cols["valid"].append(valid)
        self._cols["values"].append(values)
        self.acted |= valid
        self.prev_valid = valid
        return self.process.act(actions_full.reshape(state.shape), decision.due, state).controls

    def _close_previous(self, outcome: Outcome) -> None:
        """Rewards and dones of the previous decision's samples, measured now."""
        if not self._cols["valid"]:
            return
        prev = self.prev_valid
        total = np.zeros(prev.size)
        for key, val in outcome.terms.items():
            val = np.where(prev, val.reshape(-1), 0.0)
            self.terms[key] += float(val.sum())
            total += val
        self._cols["rewards"].append(total)
        self._cols["dones"].append((prev & outcome.ends.reshape(-1)).astype(np.float64))

    def finish(self, state: TrafficState, passed: np.ndarray | None = None) -> Rollout:
        """Close the last decision (every flight has arrived or the time limit hit)."""
        self._close_previous(self.process.close(state, passed))
        # Flights still airborne at the time limit are cut: treat them as ended.
        self._cols["dones"][-1] = self.prev_valid.astype(np.float64)
        cols = {k: np.stack(v) for k, v in self._cols.items()}
        samples = {k: np.concatenate(v) if v else np.zeros(0) for k, v in self._samples.items()}
        return Rollout(
            own=samples["own"],
            intruders=samples["intruders"],
            mask=samples["mask"],
            actions=samples["actions"],
            logprobs=samples["logprobs"],
            valid=cols["valid"],
            values=cols["values"],
            rewards=cols["rewards"],
            dones=cols["dones"],
            terms=dict(self.terms),
            agents=int(self.acted.sum()),
        )

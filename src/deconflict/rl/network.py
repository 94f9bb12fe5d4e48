"""Shared actor-critic with attention over a variable number of intruders (D2MAV-A lineage).

Ownship and each intruder are embedded by a dense layer; each intruder's score
is the dot product of its embedding with a projection of the ownship embedding
(the same bilinear form as projecting every intruder, ``(W e_i)·e_o = e_i·(Wᵀ e_o)``,
at the cost of one projection per ownship instead of one per intruder);
softmax over the *present* intruders (a mask, not zero padding) weights their
embeddings into a context vector; context ⊕ ownship embedding go through two
dense layers to the policy logits and the value (or, with ``separate_critic``, the
value reads a second encoder of the same form). An absent intruder never
changes the output, whatever its (padding) features hold.

Only present intruders are embedded at all: the (owner, slot) pairs of the mask
are packed first, so the cost follows the intruders seen (a third of ``k_max`` on
the paper's traffic: 2.5 of 8), not the padding. PPO's update ran 1.5–1.8× faster
than with every slot embedded (measured on one update's 50,000 samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class NetworkConfig:
    """Sizes of the attention actor-critic."""

    own_features: int
    """Ownship feature count."""
    intruder_features: int
    """Per-intruder feature count."""
    width: int = 128
    """Embedding and hidden width."""
    n_actions: int = 3
    """Discrete actions (−Δv, hold, +Δv)."""
    separate_critic: bool = False
    """The value has its own encoder instead of sharing the policy's (False in every model
    file written before the option, which read as before)."""


class AttentionEncoder(nn.Module):
    """Ownship ⊕ attention context over the present intruders → a hidden vector (m, width)."""

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__()
        w = config.width
        self.own_embed = nn.Linear(config.own_features, w)
        self.intruder_embed = nn.Linear(config.intruder_features, w)
        self.query = nn.Linear(w, w, bias=False)
        self.trunk = nn.Sequential(nn.Linear(2 * w, w), nn.ReLU(), nn.Linear(w, w), nn.ReLU())

    def encode(
        self, own: torch.Tensor, intruders: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """Hidden vectors (m, width); the arguments as :meth:`AttentionActorCritic.forward`'s."""
        e_own = torch.relu(self.own_embed(own))  # (m, w)
        query = self.query(e_own)  # (m, w)
        # Only the present intruders are embedded: P (owner, slot) pairs, packed.
        rows, cols = mask.nonzero(as_tuple=True)
        e_int = torch.relu(self.intruder_embed(intruders[rows, cols]))  # (P, w)
        score = (e_int * query[rows]).sum(-1) / math.sqrt(e_own.shape[-1])  # (P,)
        # Absent slots score the lowest finite number: exp() makes their weight exactly 0
        # beside any present intruder, and a row with none stays finite (its uniform weights
        # are never gathered, so its context is zero).
        lowest = torch.finfo(score.dtype).min
        scores = torch.full(mask.shape, lowest, dtype=score.dtype).index_put((rows, cols), score)
        weights = torch.softmax(scores, dim=-1)[rows, cols]  # (P,)
        context = torch.zeros_like(e_own).index_add(0, rows, weights[:, None] * e_int)  # (m, w)
        hidden: torch.Tensor = self.trunk(torch.cat([context, e_own], dim=-1))
        return hidden


class AttentionActorCritic(AttentionEncoder):
    """π(a | s) and V(s) for one agent, batched over agents.

    Its own encoder layers are the policy's. With ``separate_critic`` the value has an
    encoder of its own (``critic``), so value-loss gradients never move the features the
    policy reads; otherwise the value head reads the policy's hidden vector.
    """

    def __init__(self, config: NetworkConfig) -> None:
        super().__init__(config)
        self.config = config
        self.policy_head = nn.Linear(config.width, config.n_actions)
        self.value_head = nn.Linear(config.width, 1)
        self.critic = AttentionEncoder(config) if config.separate_critic else None
        nn.init.orthogonal_(self.policy_head.weight, gain=0.01)
        nn.init.zeros_(self.policy_head.bias)

    def forward(
        self, own: torch.Tensor, intruders: torch.Tensor, mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Policy logits (m, n_actions) and values (m,).

        Args:
            own: ownship features, (m, own_features).
            intruders: intruder features, (m, k, intruder_features); rows past the mask are ignored.
            mask: intruder present, (m, k) [bool].
        """
        hidden = self.encode(own, intruders, mask)
        critic = hidden if self.critic is None else self.critic.encode(own, intruders, mask)
        return self.policy_head(hidden), self.value_head(critic).squeeze(-1)

    def logits(
        self, own: torch.Tensor, intruders: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """Policy logits alone (what acting needs; the same numbers as :meth:`forward`'s)."""
        logits: torch.Tensor = self.policy_head(self.encode(own, intruders, mask))
        return logits

    def value_parameter_prefixes(self) -> tuple[str, ...]:
        """Names' prefixes of the parameters that only the value uses."""
        return ("value_head.",) if self.critic is None else ("value_head.", "critic.")

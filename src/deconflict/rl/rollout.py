"""Rollout collection through the real simulator: a decision hook that samples the shared
policy for every airborne aircraft of a batch, and the dense buffers PPO learns from.

Samples are stored densely per decision instant over all slots of the batch,
shape (decisions, batch · n_max), with a ``valid`` mask: each agent's decisions
are consecutive, so GAE runs over the arrays without per-agent Python loops.
The reward of the action taken at decision d is measured at decision d + 1
(or when the flight arrives): nearest observed intruder, time, speed change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from deconflict.airspace.network import AircraftPerformance
from deconflict.rl.network import AttentionActorCritic
from deconflict.rl.observations import Scales, build_features
from deconflict.rl.rewards import REWARD_TERMS, RewardWeights, reward_terms, speed_ratio
from deconflict.sim.state import ARRIVED, Controls, TrafficState
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import advisory_targets, observe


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


def nearest_airborne_m(state: TrafficState) -> np.ndarray:
    """Distance from every aircraft to the nearest other airborne one, +inf if none, (batch, n).

    The safety reward counts every neighbour, not only the observed (detected) ones: an
    aircraft that slows down into the path of the one behind shares the penalty, so a
    shared policy cannot buy its own safety by pushing conflicts onto its followers.
    """
    air = state.airborne
    rel = state.xy_m[:, :, None, :] - state.xy_m[:, None, :, :]
    dist = np.hypot(rel[..., 0], rel[..., 1])
    both = air[:, :, None] & air[:, None, :]
    np.einsum("bii->bi", both)[...] = False
    return np.where(both, dist, np.inf).min(axis=-1)


class TrainingHook:
    """Samples the shared policy at every decision instant and records what PPO needs."""

    def __init__(
        self,
        net: AttentionActorCritic,
        detector: IntruderDetector,
        scales: Scales,
        aircraft: AircraftPerformance,
        weights: RewardWeights,
        nominal_time_s: np.ndarray,
        generator: torch.Generator,
        ceiling: str = "max",
        retire_overtime: bool = True,
    ) -> None:
        """Args: ``nominal_time_s`` is route length / cruise per slot, (batch, n_max) [s];
        ``retire_overtime``: a flight past T ends its trajectory (−1, then no longer
        controlled or learned from; it flies on at its last speed), else the −1 is paid
        once and the flight stays controlled and learned from, as in evaluation."""
        self.net, self.detector, self.scales = net, detector, scales
        self.aircraft, self.weights, self.generator, self.ceiling = (
            aircraft,
            weights,
            generator,
            ceiling,
        )
        self.max_time_s = weights.max_time_factor * nominal_time_s.reshape(-1)
        m = nominal_time_s.size
        self.retire_overtime = retire_overtime
        self.flagged = np.zeros(m, dtype=bool)  # past T: −1 paid (and retired if retiring)
        self.prev_valid = np.zeros(m, dtype=bool)
        self.prev_changed = np.zeros(m, dtype=bool)
        self._cols: dict[str, list[np.ndarray]] = {
            k: [] for k in ("valid", "values", "rewards", "dones")
        }
        self._samples: dict[str, list[np.ndarray]] = {
            k: [] for k in ("own", "intruders", "mask", "actions", "logprobs")
        }
        self.terms = dict.fromkeys(REWARD_TERMS, 0.0)
        self.acted = np.zeros(m, dtype=bool)

    def __call__(self, t_s: float, state: TrafficState) -> Controls:
        obs = observe(t_s, state, self.detector.routes, self.detector)
        due = obs.due.reshape(-1)
        if self.retire_overtime:  # no longer controlled or learned from
            due = due & ~self.flagged
        over = due & ~self.flagged & (t_s - state.depart_s.reshape(-1) > self.max_time_s)
        self._close_previous(nearest_airborne_m(state).reshape(-1), state, over)
        self.flagged |= over
        if self.retire_overtime:
            due &= ~over
        valid = due
        values = np.zeros(due.size)
        actions_full = np.full(due.size, 1, dtype=np.int64)
        if due.any():
            feats = build_features(obs, self.scales)
            own = feats.own.reshape(-1, feats.own.shape[-1])[due]
            intr = feats.intruders.reshape(-1, *feats.intruders.shape[-2:])[due]
            mask = feats.mask.reshape(-1, feats.mask.shape[-1])[due]
            with torch.no_grad():
                logits, value = self.net(
                    torch.from_numpy(own), torch.from_numpy(intr), torch.from_numpy(mask)
                )
                probs = torch.softmax(logits, -1)
                action = torch.multinomial(probs, 1, generator=self.generator)[:, 0]
                logp = torch.log(probs.gather(1, action[:, None])[:, 0] + 1e-12)
            actions_full[due] = action.numpy()
            values[due] = value.numpy()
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
        shape = state.shape
        targets = advisory_targets(
            actions_full.reshape(shape),
            valid.reshape(shape),
            state.target_mps,
            state.cruise_mps,
            self.aircraft,
            self.ceiling,
        )
        flat_t = targets.reshape(-1)
        self.prev_changed = (
            valid & ~np.isnan(flat_t) & (np.abs(flat_t - state.target_mps.reshape(-1)) > 1e-9)
        )
        self.prev_valid = valid
        return Controls(target_speed_mps=targets)

    def _close_previous(self, nearest_m: np.ndarray, state: TrafficState, over: np.ndarray) -> None:
        """Rewards and dones of the previous decision's samples, measured now."""
        if not self._cols["valid"]:
            return
        prev = self.prev_valid
        arrived = state.status.reshape(-1) == ARRIVED
        near = np.where(arrived, np.inf, nearest_m)
        ratio = speed_ratio(state).reshape(-1)
        terms = reward_terms(near, self.prev_changed, over, self.weights, ratio)
        total = np.zeros(prev.size)
        for key, val in terms.items():
            val = np.where(prev, val, 0.0)
            self.terms[key] += float(val.sum())
            total += val
        self._cols["rewards"].append(total)
        ends = arrived | over if self.retire_overtime else arrived
        self._cols["dones"].append((prev & ends).astype(np.float64))

    def finish(self, state: TrafficState) -> Rollout:
        """Close the last decision (every flight has arrived or the time limit hit)."""
        nearest = np.full(state.status.size, np.inf)
        self._close_previous(nearest, state, np.zeros(state.status.size, dtype=bool))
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

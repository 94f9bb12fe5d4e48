"""The learned policy's decision problem (the MDP), defined once: observe, act, reward.

Both ways of driving the learner go through :class:`DecisionProcess`: the trainer's rollout
hook (:class:`~deconflict.rl.rollout.TrainingHook`, whole batches of episodes) and the
PettingZoo env (:class:`~deconflict.rl.env.DeconflictParallelEnv`, one episode). At every
decision instant:

- :meth:`DecisionProcess.observe` gives a :class:`Decision`: the normalised features of every
  aircraft, the ones due for an action, and the :class:`Outcome` of the previous decision's
  actions measured now (every reward term, and whose trajectory ended);
- :meth:`DecisionProcess.act` turns actions {0: −Δv, 1: hold, 2: +Δv} into the simulator's
  :class:`~deconflict.sim.state.Controls` and the mask of changed commands, which the next
  outcome charges the action penalty.

The reward of the action taken at decision d is thus measured at decision d + 1: distance to
the nearest airborne neighbour, the time terms, the speed change. The process keeps the only
per-episode memory the reward needs: the flights whose maximum flying time T has passed (its
−1 is paid once) and the last changed mask.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deconflict.airspace.network import AircraftPerformance
from deconflict.rl.observations import Features, Scales, build_features
from deconflict.rl.rewards import RewardWeights, reward_terms, speed_ratio
from deconflict.sim.batch import RunningBatch
from deconflict.sim.routes import RouteTable
from deconflict.sim.separation import LEVELS
from deconflict.sim.simulator import speed_changed
from deconflict.sim.state import (
    ARRIVED,
    Controls,
    TrafficState,
    pack_airborne,
    unpack_airborne,
)
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import Observation, advisory_targets, observe_airborne


@dataclass(frozen=True)
class Outcome:
    """What the previous decision's actions led to, measured now; arrays (batch, n_max)."""

    terms: dict[str, np.ndarray]
    """Every term of :data:`~deconflict.rl.rewards.REWARD_TERMS`, for every slot (a driver
    keeps those of the agents that acted)."""
    ends: np.ndarray
    """The agent's trajectory ends here: it arrived, or (when retiring) T passed [bool]."""

    @property
    def total(self) -> np.ndarray:
        """Reward: the sum of the terms, (batch, n_max)."""
        total = np.zeros(self.ends.shape)
        for value in self.terms.values():
            total += value
        return total


@dataclass(frozen=True)
class Decision:
    """One decision instant of a batch: what the agents see, and the last actions' outcome."""

    observation: Observation
    """The tactical observation (positions, intruders) of the airborne aircraft, packed
    (:func:`~deconflict.sim.state.pack_airborne`): column j is slot ``slot[:, j]``."""
    slot: np.ndarray
    """Slot of every column of ``observation``, (batch, width) [int]."""
    features: Features
    """Policy inputs of every slot, (batch, n_max, ...): zeros where not airborne."""
    due: np.ndarray
    """Agents that act now: airborne, and not retired past T, (batch, n_max) [bool]."""
    outcome: Outcome
    """Reward and ends of the previous decision's actions (meaningless at the first one)."""


@dataclass(frozen=True)
class Action:
    """The simulator's side of one decision's actions."""

    controls: Controls
    """Commanded speeds (NaN: keep) for the simulator."""
    changed: np.ndarray
    """Where the action changed the commanded speed, (batch, n_max) [bool]."""


def nearest_airborne_m(
    state: TrafficState, packed: tuple[TrafficState, np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """Distance from every airborne aircraft to the nearest other airborne one, (batch, n);
    +inf if there is none, and for aircraft not airborne. ``packed``: :func:`pack_airborne`
    of ``state`` already made (any width), so a decision packs once.

    The safety reward counts every neighbour, not only the observed (detected) ones: an
    aircraft that slows down into the path of the one behind shares the penalty, so a
    shared policy cannot buy its own safety by pushing conflicts onto its followers.
    Computed over the airborne aircraft packed: quadratic in those, not in the day's flights.
    """
    packed_state, slot, valid = packed if packed is not None else pack_airborne(state)
    xy = packed_state.xy_m
    rel = xy[:, :, None, :] - xy[:, None, :, :]
    dist = np.hypot(rel[..., 0], rel[..., 1])
    both = valid[:, :, None] & valid[:, None, :]
    np.einsum("bii->bi", both)[...] = False
    nearest = np.where(both, dist, np.inf).min(axis=-1)
    return unpack_airborne(nearest, slot, valid, state.shape[1], np.inf)


def interval_passes(batch: RunningBatch, weights: RewardWeights) -> np.ndarray | None:
    """What :meth:`DecisionProcess.observe` charges besides the instant's distance: with
    ``weights.nmac_interval``, the slots of ``batch`` whose NMAC encounter ended since the last
    call (called at every decision instant: inside 150 m at some time of the interval just
    flown, outside now); None without it (the paper's reward).
    """
    if not weights.nmac_interval:
        return None
    return batch.ended_encounters(LEVELS.index("nmac"))


def unpack_features(packed: Features, slot: np.ndarray, valid: np.ndarray, n_max: int) -> Features:
    """Features of the ``valid`` packed columns back in their slots, zeros (mask False)
    elsewhere, (batch, n_max, ...)."""
    own, intruders, mask = (
        unpack_airborne(a, slot, valid, n_max) for a in (packed.own, packed.intruders, packed.mask)
    )
    return Features(own, intruders, mask)


def nominal_time_s(routes: RouteTable, state: TrafficState) -> np.ndarray:
    """Route length / cruise speed of every slot, (batch, n_max) [s] (T is a multiple of it)."""
    return routes.length_m[state.route] / state.cruise_mps


class DecisionProcess:
    """The decision problem of one batch of episodes, from its first decision to its end."""

    def __init__(
        self,
        detector: IntruderDetector,
        scales: Scales,
        aircraft: AircraftPerformance,
        weights: RewardWeights,
        nominal_s: np.ndarray,
        *,
        ceiling: str = "max",
        retire_overtime: bool = True,
    ) -> None:
        """Start the decision problem of one batch.

        Args:
            detector: intruder detection on the simulated network.
            scales: feature normalisation.
            aircraft: speed envelope and Δv of the actions.
            weights: reward weights; T = ``weights.max_time_factor`` × nominal time.
            nominal_s: nominal flight time per slot (:func:`nominal_time_s`), (batch, n_max) [s].
            ceiling: what +Δv speeds up toward (see
                :func:`~deconflict.tactical.policy.advisory_targets`).
            retire_overtime: a flight past T ends its trajectory (−1, then it is no longer
                an agent; it flies on at its last speed), else it pays −1 once and stays one.
        """
        self.detector, self.scales, self.aircraft = detector, scales, aircraft
        self.weights, self.ceiling, self.retire_overtime = weights, ceiling, retire_overtime
        self.max_time_s = weights.max_time_factor * nominal_s  # (batch, n_max) [s]
        self.overtime = np.zeros(nominal_s.shape, dtype=bool)
        """T has passed (its −1 paid), (batch, n_max) [bool]."""
        self.changed = np.zeros(nominal_s.shape, dtype=bool)
        """The last actions' changed commands, charged at the next outcome [bool]."""

    def agents(self, state: TrafficState) -> np.ndarray:
        """Aircraft that are agents now: airborne and not retired, (batch, n_max) [bool]."""
        return state.airborne & ~self.overtime if self.retire_overtime else state.airborne

    def observe(
        self, t_s: float, state: TrafficState, passed: np.ndarray | None = None
    ) -> Decision:
        """The decision instant ``t_s``: features, due agents, and the last actions' outcome.

        Detection and features are computed on the airborne aircraft packed
        (:func:`~deconflict.tactical.policy.observe_airborne`) and put back in their slots:
        the same values as on every slot, at the cost of the airborne only. ``passed``: the
        slots whose NMAC encounter ended in the interval just flown
        (:meth:`~deconflict.sim.batch.RunningBatch.ended_encounters`), charged the NMAC
        penalty with ``weights.nmac_interval`` (:func:`interval_passes`).
        """
        obs, packed, slot, valid = observe_airborne(t_s, state, self.detector)
        features = unpack_features(build_features(obs, self.scales), slot, valid, state.shape[1])
        # T passes now: the −1 is paid once, at the first decision after it.
        over = state.airborne & ~self.overtime & (t_s - state.depart_s > self.max_time_s)
        nearest = nearest_airborne_m(state, (packed, slot, valid))
        outcome = self._outcome(state, nearest, over, passed)
        self.overtime |= over
        return Decision(obs, slot, features, self.agents(state), outcome)

    def act(self, actions: np.ndarray, due: np.ndarray, state: TrafficState) -> Action:
        """Commanded speeds of ``actions`` {0: −Δv, 1: hold, 2: +Δv}, (batch, n_max) [int], for
        the ``due`` agents; their changed commands are charged at the next outcome."""
        targets = advisory_targets(
            actions, due, state.target_mps, state.cruise_mps, self.aircraft, self.ceiling
        )
        self.changed = due & speed_changed(targets, state.target_mps)
        return Action(Controls(target_speed_mps=targets), self.changed)

    def close(self, state: TrafficState, passed: np.ndarray | None = None) -> Outcome:
        """Outcome of the last actions when the batch ends (every flight arrived, or the time
        limit): no T passes any more and no neighbour is counted at the instant, as training
        always had it (``passed`` as in :meth:`observe`)."""
        inf = np.full(state.shape, np.inf)
        return self._outcome(state, inf, np.zeros(state.shape, dtype=bool), passed)

    def _outcome(
        self,
        state: TrafficState,
        nearest_m: np.ndarray,
        over: np.ndarray,
        passed: np.ndarray | None,
    ) -> Outcome:
        arrived = state.status == ARRIVED
        near = np.where(arrived, np.inf, nearest_m)
        if not self.weights.nmac_interval:
            passed = None
        terms = reward_terms(near, self.changed, over, self.weights, speed_ratio(state), passed)
        return Outcome(terms, arrived | over if self.retire_overtime else arrived)

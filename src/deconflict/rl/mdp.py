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
from functools import cached_property

import numpy as np

from deconflict.airspace.network import AircraftPerformance
from deconflict.rl.inputs import AgentInputs, InputBuilder
from deconflict.rl.observations import Features, Scales
from deconflict.rl.rewards import RewardWeights, reward_terms, speed_ratio
from deconflict.sim.batch import RunningBatch
from deconflict.sim.routes import RouteTable
from deconflict.sim.separation import LEVELS
from deconflict.sim.simulator import speed_changed
from deconflict.sim.state import (
    ARRIVED,
    Controls,
    TrafficState,
)
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import advisory_targets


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

    inputs: AgentInputs
    """Policy inputs of the airborne aircraft, row-major, and their nearest-neighbour
    distances (:class:`~deconflict.rl.inputs.AgentInputs`)."""
    due: np.ndarray
    """Agents that act now: airborne, and not retired past T, (batch, n_max) [bool]."""
    outcome: Outcome
    """Reward and ends of the previous decision's actions (meaningless at the first one)."""

    @cached_property
    def features(self) -> Features:
        """Policy inputs of every slot, (batch, n_max, ...): zeros where not airborne."""
        return self.inputs.unpacked()

    def due_features(self) -> Features:
        """Policy inputs of the due agents, row-major over (row, slot): the network's batch."""
        f = self.inputs.features
        pick = self.due[self.inputs.airborne]
        if pick.all():
            return f
        return Features(f.own[pick], f.intruders[pick], f.mask[pick])


@dataclass(frozen=True)
class Action:
    """The simulator's side of one decision's actions."""

    controls: Controls
    """Commanded speeds (NaN: keep) for the simulator."""
    changed: np.ndarray
    """Where the action changed the commanded speed, (batch, n_max) [bool]."""


def interval_passes(batch: RunningBatch, weights: RewardWeights) -> np.ndarray | None:
    """What :meth:`DecisionProcess.observe` charges besides the instant's distance: with
    ``weights.nmac_interval``, the slots of ``batch`` whose NMAC encounter ended since the last
    call (called at every decision instant: inside 150 m at some time of the interval just
    flown, outside now); None without it (the paper's reward).
    """
    if not weights.nmac_interval:
        return None
    return batch.ended_encounters(LEVELS.index("nmac"))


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
        self.inputs = InputBuilder(detector, scales)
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

        Detection, features and nearest-neighbour distances come from one compiled pass over
        the airborne aircraft (:class:`~deconflict.rl.inputs.InputBuilder`), the numbers of
        their definitions in array operations (:class:`~deconflict.rl.inputs.NumpyInputs`) at
        a fraction of their cost. ``passed``: the slots whose NMAC encounter ended in the
        interval just flown (:meth:`~deconflict.sim.batch.RunningBatch.ended_encounters`),
        charged the NMAC penalty with ``weights.nmac_interval`` (:func:`interval_passes`).
        """
        inputs = self.inputs(state)
        # T passes now: the −1 is paid once, at the first decision after it.
        over = state.airborne & ~self.overtime & (t_s - state.depart_s > self.max_time_s)
        outcome = self._outcome(state, inputs.nearest_m, over, passed)
        self.overtime |= over
        return Decision(inputs, self.agents(state), outcome)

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

"""A PettingZoo ``ParallelEnv`` of one episode, for plugging in other learners.

Agents are the airborne flights (named by their slot, ``flight_00`` ...): an
agent appears when its flight departs and terminates when it arrives (or, with
``retire_overtime``, when its maximum flying time T passes); the episode is
truncated at the simulator's time limit. Every ``step`` is one decision interval.
Observations, actions and rewards are those our own training uses, from the same
:class:`~deconflict.rl.mdp.DecisionProcess`: dictionaries of the normalised features
(``own``, ``intruders``, ``mask``), actions {0: −Δv, 1: hold, 2: +Δv}, rewards the
paper's R(s) + R(t) + R(a) with the terms in ``infos[agent]["reward_terms"]``.
:meth:`DeconflictParallelEnv.state` is the global state (every flight's ownship
features, position and status), for centralised critics.

Seeding: ``reset(seed=s)`` re-seeds the schedule generator, the episode's only source of
randomness (DCB planning and flight are deterministic), so the same seed and the same
actions give the same episode, step for step; ``reset()`` draws the next schedule of
that stream (of fresh OS entropy if the env was never seeded). Our training steps whole
batches of episodes at once (:mod:`deconflict.rl.train`) rather than this class.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from deconflict.airspace import load_scenario
from deconflict.demand import generate_schedule, resolve_interval_s
from deconflict.rl.mdp import (
    Decision,
    DecisionProcess,
    interval_passes,
    nominal_time_s,
)
from deconflict.rl.observations import INTRUDER_FEATURES, OWN_FEATURES, Scales
from deconflict.rl.rewards import RewardWeights, check_interval_threshold
from deconflict.sim import ARRIVED, WAITING, Episode, SimConfig, Simulator
from deconflict.strategic import StrategicOptions, make_planner
from deconflict.tactical.detection import IntruderDetector

STATE_FEATURES = (*OWN_FEATURES, "x", "y", "waiting", "airborne", "arrived")
"""Per-flight columns of :meth:`DeconflictParallelEnv.state`: the ownship features (zeros
unless airborne), the position in the network frame over the longest route, the status."""


class DeconflictParallelEnv(ParallelEnv):  # type: ignore[misc]
    """One episode of a scenario at a time, as a PettingZoo parallel environment."""

    metadata = {"name": "deconflict_v0", "render_modes": []}

    def __init__(
        self,
        scenario: str = "icm-paper-v1",
        level: str = "high",
        capacity: int | None = None,
        dcb_method: str = "heuristic",
        detection: str = "forward",
        range_m: float = 1500.0,
        k_max: int = 8,
        flights_per_route: int = 10,
        reward: RewardWeights | None = None,
        sim: SimConfig | None = None,
        retire_overtime: bool = False,
    ) -> None:
        """Build the env; the arguments are those of a training run (:class:`TrainConfig
        <deconflict.rl.train.TrainConfig>`), except:

        Args:
            flights_per_route: flights of each route in every episode.
            sim: simulator settings (default: fly on through a MAC, as training does).
            retire_overtime: a flight past its maximum flying time T pays −1 and terminates
                (it flies on at its last speed), as in training; False: it pays −1 once and
                stays an agent until it arrives, as every flight does in evaluation.
        """
        self.network = load_scenario(scenario)
        self.interval_s = resolve_interval_s(level, None)
        self.flights_per_route = flights_per_route
        method = "separation" if capacity is None else dcb_method
        self.planner = make_planner(method, StrategicOptions(capacity=capacity))
        # Flies on through a MAC by default, as training does (see RolloutRunner).
        self.simulator = Simulator(self.network, sim or SimConfig(on_mac="continue"))
        self.detector = IntruderDetector(self.network, detection, range_m, k_max)
        longest = float(max(r.length_m for r in self.network.routes))
        self.scales = Scales.of(
            longest, range_m, self.simulator.config.nmac_m, self.network.aircraft
        )
        self.weights = reward or RewardWeights()
        check_interval_threshold(self.weights, self.simulator.config.nmac_m)
        n = flights_per_route * len(self.network.routes)
        self.possible_agents = [f"flight_{k:02d}" for k in range(n)]
        self.agents: list[str] = []
        self.state_space = spaces.Box(-np.inf, np.inf, (n, len(STATE_FEATURES)), np.float32)
        self.retire_overtime = retire_overtime
        self._k_max = k_max
        self._rng = np.random.default_rng()
        self._batch: Any = None
        self._process: DecisionProcess | None = None
        self._decision: Decision | None = None

    @functools.cache  # noqa: B019 - PettingZoo requires the same object per agent
    def observation_space(self, agent: str) -> spaces.Space:
        """Features of the ownship and of up to ``k_max`` intruders, with their mask."""
        return spaces.Dict(
            {
                "own": spaces.Box(-np.inf, np.inf, (len(OWN_FEATURES),), np.float32),
                "intruders": spaces.Box(
                    -np.inf, np.inf, (self._k_max, len(INTRUDER_FEATURES)), np.float32
                ),
                "mask": spaces.MultiBinary(self._k_max),
            }
        )

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Space:
        """{0: −Δv, 1: hold, 2: +Δv}."""
        return spaces.Discrete(3)

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Draw a new schedule (DCB-conditioned if a capacity was given) and fly to the first
        decision with an agent; ``seed`` re-seeds the schedule stream (see the module)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        sched = generate_schedule(
            self.network,
            self._rng,
            interval_s=self.interval_s,
            flights_per_route=self.flights_per_route,
        )
        episode = Episode(sched, self.planner(sched, self.network).release_s)
        self._batch = self.simulator.start([episode])
        self._process = DecisionProcess(
            self.detector,
            self.scales,
            self.network.aircraft,
            self.weights,
            nominal_time_s(self.simulator.routes, self._batch.state),
            retire_overtime=self.retire_overtime,
        )
        self._advance_to_traffic(self._process)
        passed = interval_passes(self._batch, self.weights)  # before the first decision: none
        self._decision = self._process.observe(self._batch.t_s, self._batch.state, passed)
        self.agents = self._names(self._decision.due[0])
        return self._agent_obs(self.agents), {a: {} for a in self.agents}

    def step(self, actions: dict[str, int]) -> tuple[dict, dict, dict, dict, dict]:
        """Apply one action per agent, fly one decision interval, and report."""
        process, decision = self._started()
        state = self._batch.state
        acting = list(self.agents)
        codes = np.full(state.shape, 1, dtype=np.int64)
        for name, a in actions.items():
            codes[0, self.possible_agents.index(name)] = int(a)
        self._batch.apply(process.act(codes, decision.due, state).controls)
        self._batch.step_to_next_decision()
        self._advance_to_traffic(process)
        passed = interval_passes(self._batch, self.weights)
        self._decision = process.observe(self._batch.t_s, self._batch.state, passed)
        outcome = self._decision.outcome
        total, ends = outcome.total[0], outcome.ends[0]
        now = self._names(self._decision.due[0])
        rewards, terminated, truncated, infos = {}, {}, {}, {}
        for name in dict.fromkeys(acting + now):
            k = self.possible_agents.index(name)
            new = name not in acting
            rewards[name] = 0.0 if new else float(total[k])
            terminated[name] = bool(ends[k])
            truncated[name] = bool(self._batch.done and not ends[k])  # the time limit
            infos[name] = (
                {}
                if new
                else {"reward_terms": {t: float(v[0, k]) for t, v in outcome.terms.items()}}
            )
        observations = self._agent_obs(list(rewards))
        self.agents = [a for a in now if not (terminated[a] or truncated[a])]
        return observations, rewards, terminated, truncated, infos

    @property
    def episode(self) -> Episode:
        """The schedule and releases of the episode in progress."""
        self._started()
        return self._batch.episodes[0]

    def state(self) -> np.ndarray:
        """Global state: one row of :data:`STATE_FEATURES` per flight, (n_agents, 11) [float32]."""
        _, decision = self._started()
        st = self._batch.state
        air = st.airborne[0]
        own = np.where(air[:, None], decision.features.own[0], 0.0)
        xy = np.where(air[:, None], st.xy_m[0] / self.scales.route_length_m, 0.0)
        status = np.stack([st.status[0] == WAITING, air, st.status[0] == ARRIVED], axis=-1)
        return np.concatenate([own, xy, status], axis=-1).astype(np.float32)

    def _started(self) -> tuple[DecisionProcess, Decision]:
        if self._process is None or self._decision is None:
            raise RuntimeError("the environment has no episode: call reset() first")
        return self._process, self._decision

    def _advance_to_traffic(self, process: DecisionProcess) -> None:
        """Skip decision instants without agents."""
        while not self._batch.done and not process.agents(self._batch.state).any():
            self._batch.step_to_next_decision()

    def _names(self, mask: np.ndarray) -> list[str]:
        return [self.possible_agents[k] for k in np.flatnonzero(mask)]

    def _agent_obs(self, names: list[str]) -> dict[str, dict[str, np.ndarray]]:
        _, decision = self._started()
        feats = decision.features
        out = {}
        for name in names:
            k = self.possible_agents.index(name)
            out[name] = {
                "own": feats.own[0, k],
                "intruders": feats.intruders[0, k],
                "mask": feats.mask[0, k].astype(np.int8),
            }
        return out

"""A PettingZoo ``ParallelEnv`` of one episode, for plugging in other learners.

Agents are the airborne flights (named by their slot, ``flight_00`` ...): an
agent appears when its flight departs and terminates when it arrives; the
episode is truncated at the simulator's time limit. Every ``step`` is one
decision interval. Observations are dictionaries of the same normalised
features the built-in learner uses (``own``, ``intruders``, ``mask``), actions
are {0: −Δv, 1: hold, 2: +Δv}, rewards the paper's R(s) + R(t) + R(a) with the
terms in ``infos[agent]["reward_terms"]``. Our own training does not go through
this class: it steps whole batches of episodes at once (:mod:`deconflict.rl.train`).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from deconflict.airspace import load_scenario
from deconflict.demand import generate_schedule, resolve_interval_s
from deconflict.rl.observations import INTRUDER_FEATURES, OWN_FEATURES, Scales, build_features
from deconflict.rl.rewards import RewardWeights, reward_terms, speed_ratio
from deconflict.rl.rollout import nearest_airborne_m
from deconflict.sim import ARRIVED, Episode, SimConfig, Simulator
from deconflict.sim.state import Controls
from deconflict.strategic import StrategicOptions, make_planner
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import Observation, advisory_targets, observe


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
    ) -> None:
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
        n = flights_per_route * len(self.network.routes)
        self.possible_agents = [f"flight_{k:02d}" for k in range(n)]
        self.agents: list[str] = []
        self._k_max = k_max
        self._rng = np.random.default_rng()
        self._batch: Any = None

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
        decision with an airborne flight."""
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
        self._nominal = (
            self.simulator.routes.length_m[self._batch.state.route] / self._batch.state.cruise_mps
        )[0]
        self._changed = np.zeros(len(self.possible_agents), dtype=bool)
        self._overdue = np.zeros(len(self.possible_agents), dtype=bool)  # −1 already paid
        self._advance_to_traffic()
        obs = self._observe()
        self.agents = self._airborne_names()
        return self._agent_obs(obs, self.agents), {a: {} for a in self.agents}

    def step(self, actions: dict[str, int]) -> tuple[dict, dict, dict, dict, dict]:
        """Apply one action per agent, fly one decision interval, and report."""
        state = self._batch.state
        acting = list(self.agents)
        codes = np.full(state.shape, 1, dtype=np.int64)
        for name, a in actions.items():
            codes[0, self.possible_agents.index(name)] = int(a)
        due = state.airborne.copy()
        targets = advisory_targets(
            codes, due, state.target_mps, state.cruise_mps, self.network.aircraft, ceiling="max"
        )
        self._changed = (
            due & ~np.isnan(targets) & (np.abs(np.nan_to_num(targets) - state.target_mps) > 1e-9)
        )[0]
        self._batch.apply(Controls(target_speed_mps=targets))
        self._batch.step_to_next_decision()
        self._advance_to_traffic()
        obs = self._observe()
        status = self._batch.state.status[0]
        t_air = self._batch.t_s - self._batch.state.depart_s[0]
        over = (t_air > self.weights.max_time_factor * self._nominal) & ~self._overdue
        over &= status != ARRIVED
        self._overdue |= over  # the over-time penalty is paid once, when T passes
        near = np.where(status == ARRIVED, np.inf, nearest_airborne_m(self._batch.state)[0])
        ratio = speed_ratio(self._batch.state)[0]
        terms = reward_terms(near, self._changed, over, self.weights, ratio)
        total = np.sum(list(terms.values()), axis=0)
        truncate = self._batch.done and bool(np.any(status != ARRIVED))
        now = self._airborne_names()
        rewards, terminated, truncated, infos = {}, {}, {}, {}
        for name in dict.fromkeys(acting + now):
            k = self.possible_agents.index(name)
            new = name not in acting
            rewards[name] = 0.0 if new else float(total[k])
            terminated[name] = bool(status[k] == ARRIVED)
            truncated[name] = bool(truncate and status[k] != ARRIVED)
            infos[name] = (
                {} if new else {"reward_terms": {t: float(v[k]) for t, v in terms.items()}}
            )
        observations = self._agent_obs(obs, list(rewards))
        self.agents = [a for a in now if not (terminated[a] or truncated[a])]
        return observations, rewards, terminated, truncated, infos

    def _advance_to_traffic(self) -> None:
        """Skip decision instants with nobody airborne."""
        while not self._batch.done and not self._batch.state.airborne.any():
            self._batch.step_to_next_decision()

    def _airborne_names(self) -> list[str]:
        air = self._batch.state.airborne[0]
        return [self.possible_agents[k] for k in np.flatnonzero(air)]

    def _observe(self) -> Observation:
        return observe(self._batch.t_s, self._batch.state, self.detector.routes, self.detector)

    def _agent_obs(self, obs: Observation, names: list[str]) -> dict[str, dict[str, np.ndarray]]:
        feats = build_features(obs, self.scales)
        out = {}
        for name in names:
            k = self.possible_agents.index(name)
            out[name] = {
                "own": feats.own[0, k],
                "intruders": feats.intruders[0, k],
                "mask": feats.mask[0, k].astype(np.int8),
            }
        return out

"""The configuration of a training run (:class:`TrainConfig`), checked when it is made."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from deconflict.checks import POSITIVE_INT, SEED, Range
from deconflict.errors import InputError
from deconflict.rl.mixture import Condition, per_condition
from deconflict.rl.ppo import PPOConfig
from deconflict.rl.rewards import RewardWeights, check_interval_threshold
from deconflict.sim.config import DECISION_INTERVAL_S, DT_S, SimConfig

TRAIN_RANGES: dict[str, Range] = {
    "episodes": Range(1, 1_000_000_000),
    "episodes_per_update": Range(1, 100_000),
    "pool_size": Range(1, 1_000_000),
    "eval_every": POSITIVE_INT,
    "eval_episodes": Range(1, 100_000),
    "heldout_episodes": Range(0, 100_000),
    "seed": SEED,
    "range_m": Range(0, 100_000, lo_open=True, unit="m"),
    "k_max": Range(1, 256),
    "width": Range(1, 4096),
    "dt_s": DT_S,
    "decision_interval_s": DECISION_INTERVAL_S,
}
"""Allowed value of each numeric :class:`TrainConfig` field (CLI option ``--<name>``)."""
TRAIN_DCB_METHODS = ("heuristic", "milp")
"""Planners that may condition the training tables."""

SELECTION_SEED_OFFSET = 10_000
"""The selection tables' root seed is the run's seed plus this."""
HELDOUT_SEED_OFFSET = 20_000
"""The held-out tables' root seed is the run's seed plus this."""

EVAL_COLUMNS = ("eval_nmac_per_fh", "eval_lowc_per_fh", "eval_airborne_delay_s", "eval_score")
"""Log columns filled at evaluation updates (NaN elsewhere)."""


SELECTION_COUNTS = ("intervals", "encounters")
"""NMAC counts a selection score can be made of (``--selection-count``): ``intervals``, the
decision intervals a pair spends inside 150 m (``nmac_pair_steps``, what the reward
penalises); ``encounters``, the entries into 150 m (``nmac_encounters``, the count that the
default basis' estimated MACs multiply)."""

LOWC_WEIGHT = 1e-3
"""Weight of LoWC intervals per flight hour in every selection score (a tie-break: NMACs first)."""

CAP_OFFSET = 1e6
"""With ``selection_cap``: what an update over the cap adds to its pooled score, so that it
is kept only when no update is under the cap (no selection score comes near it)."""

OPTIONAL_SELECTION = ("selection_capacity", "selection_count", "selection_cap", "keep_evaluated")
"""Selection options left out of the saved configuration at their defaults."""

MIXTURE_REPLACES = ("scenario", "capacity", "level", "heldout_capacity")
"""Fields a mixture's conditions replace (left at their defaults, and out of its config)."""

STEP_OPTIONS = ("anneal_clip", "kl_adapt", "kl_adapt_final")
"""Step-size PPO options a run without them leaves out of its ``config.json`` (read as before
them)."""


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a training run (saved as ``config.json``)."""

    scenario: str = "icm-paper-v1"
    """Scenario name or network file."""
    capacity: int | None | tuple[int | None, ...] = 10
    """DCB capacity of the training tables; None = no DCB (Δ = 20 s only); a tuple mixes
    capacities: table k of the pool (and of the evaluation set) uses entry k mod its length."""
    dcb_method: str = "heuristic"
    """Planner that conditions the tables (``milp`` or ``heuristic``)."""
    level: str = "high"
    """Demand level of the tables."""
    pool_size: int = 100
    """Schedule tables in the pool (paper: 100)."""
    detection: str = "forward"
    """Intruder detection (``forward`` Stackelberg, or ``all``)."""
    range_m: float = 1500.0
    """Observation range [m]."""
    k_max: int = 8
    """Intruders observed per ownship (nearest first)."""
    episodes: int = 20000
    """Training episodes in total."""
    episodes_per_update: int = 32
    """Episodes flown per PPO update."""
    seed: int = 0
    """Root seed (pool, sampling, initial weights)."""
    width: int = 64
    """Attention width (the lineage's 128 costs 3x the CPU time per update)."""
    eval_every: int = 10
    """Updates between greedy evaluations for best-model selection."""
    eval_episodes: int = 32
    """Tables in the fixed selection set (the evaluations that choose ``best.pt``)."""
    heldout_episodes: int = 30
    """Held-out tables per condition, flown by ``best.pt`` and by no intervention at the end
    of the run for ``heldout.json`` (0 = none)."""
    heldout_capacity: tuple[int | None, ...] = (7, None)
    """DCB capacities of the held-out conditions, each its own row of ``heldout.json`` (None =
    no DCB), planned by ``dcb_method`` at the run's demand level."""
    selection_capacity: tuple[int | None, ...] | None = None
    """DCB capacities of the selection set (``--selection-capacity``): ``eval_episodes``
    schedules, each planned at every one of them (paired, as the held-out tables are), so the
    update kept as ``best.pt`` is the one best over all of them; None: the training
    capacities, as before the option."""
    selection_count: str = "intervals"
    """The NMAC count of the selection score (:data:`SELECTION_COUNTS`): the score is that
    count per flight hour plus 1e-3 × LoWC intervals per flight hour."""
    selection_cap: float | None = None
    """With two or more ``selection_capacity`` entries (``--selection-cap``): the most NMAC
    ``selection_count`` per flight hour an update may have on the *first* capacity's selection
    tables. An update under the cap scores on the other capacities' tables only; one over it
    scores :data:`CAP_OFFSET` plus its pooled score, so it is kept only when no update is under
    the cap. None: the pooled score of every capacity."""
    keep_evaluated: bool = False
    """Keep the model of every evaluated update as ``evaluated/update-<u>.pt``, u its row of
    ``log.csv`` (to compare selection rules after the run); False: only ``best.pt`` and
    ``last.pt``."""
    pipeline: bool = True
    """Fly the next update's episodes in a second process while this update learns (both
    cores busy). The episodes of update u are then flown with the weights before update
    u − 1 (one update of policy lag; PPO's ratio is taken against the policy that flew
    them). False: fly, then learn, in one process."""
    retire_overtime: bool = True
    """A training flight past its maximum flying time T pays −1 and is no longer controlled
    or learned from (the paper removes it); False: it pays −1 once and stays controlled and
    learned from, as every flight is in evaluation."""
    dt_s: float = 1.0
    """Integration step of the training simulator [s] (recorded in every model file)."""
    decision_interval_s: float = 5.0
    """Decision interval of the training simulator [s], a whole multiple of ``dt_s``
    (recorded in every model file; evaluation must fly the policy at the same interval)."""
    mixture: tuple[Condition, ...] | None = None
    """Training conditions (``--mixture FILE``, :mod:`deconflict.rl.mixture`): each episode
    draws one by weight. Set, it replaces ``scenario``, ``capacity``, ``level`` (and the
    held-out conditions: each mixture condition is one); None: one condition, as always."""
    init_model: str | None = None
    """Warm start (``--init-model``): a shipped policy's name or a model file whose weights
    and feature scales the run starts from (:mod:`deconflict.rl.warm_start`); None: random
    initial weights."""
    ppo: PPOConfig = field(default_factory=PPOConfig)
    """PPO hyper-parameters."""
    reward: RewardWeights = field(default_factory=RewardWeights)
    """Reward weights."""

    def __post_init__(self) -> None:
        for name, allowed in TRAIN_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f"{name} must be a number (got {value!r})")
            allowed.check(f"--{name.replace('_', '-')}", value)
        if not isinstance(self.heldout_capacity, tuple):
            raise InputError("heldout_capacity must be a tuple of capacities")
        if self.selection_capacity is not None and (
            not isinstance(self.selection_capacity, tuple) or not self.selection_capacity
        ):
            raise InputError("selection_capacity must be a non-empty tuple of capacities or None")
        if self.selection_count not in SELECTION_COUNTS:
            raise InputError(
                f"--selection-count '{self.selection_count}': use one of "
                f"{', '.join(SELECTION_COUNTS)}"
            )
        if self.selection_cap is not None:
            self._check_cap()
        for cap in (*self.capacities, *self.heldout_capacity, *(self.selection_capacity or ())):
            if cap is not None and (isinstance(cap, bool) or not isinstance(cap, int) or cap < 1):
                raise InputError(f"--capacity must be an integer >= 1 or none (got {cap!r})")
        if self.dcb_method not in TRAIN_DCB_METHODS:
            raise InputError(
                f"--dcb-method '{self.dcb_method}': use one of {', '.join(TRAIN_DCB_METHODS)}"
            )
        if self.mixture is not None and (
            not isinstance(self.mixture, tuple)
            or not self.mixture
            or not all(isinstance(c, Condition) for c in self.mixture)
        ):
            raise InputError("mixture must be a non-empty tuple of conditions")
        if self.mixture is not None:
            given = [n for n in MIXTURE_REPLACES if getattr(self, n) != _DEFAULTS[n]]
            if given:
                raise InputError(
                    f"a mixture names the network, capacity and level of every condition and "
                    f"holds out each one: leave {', '.join(given)} at their defaults"
                )
            if self.selection_capacity is not None:
                raise InputError(
                    "a mixture selects on each of its conditions: leave selection_capacity out"
                )
        if self.init_model is not None and not isinstance(self.init_model, str):
            raise InputError(f"init_model must be a model name or path (got {self.init_model!r})")
        if not isinstance(self.ppo, PPOConfig) or not isinstance(self.reward, RewardWeights):
            raise InputError("ppo and reward must be a PPOConfig and a RewardWeights")
        check_interval_threshold(self.reward, self.sim_config().nmac_m)  # also: step, interval

    def _check_cap(self) -> None:
        cap = self.selection_cap
        if isinstance(cap, bool) or not isinstance(cap, int | float) or not 0 <= cap < math.inf:
            raise InputError(
                "--selection-cap must be a finite number of NMACs per flight hour >= 0 "
                f"(got {cap!r})"
            )
        if self.selection_capacity is None or len(self.selection_capacity) < 2:
            raise InputError(
                "--selection-cap caps the first --selection-capacity and scores the others: "
                "give --selection-capacity two or more capacities (e.g. 7,none)"
            )

    def sim_config(self) -> SimConfig:
        """The simulator of training: this run's step and decision interval. Training flies on
        through a MAC, as the shipped policies were trained: removing a collided aircraft
        would end its NMAC penalties and make a collision cheaper than a long near miss."""
        return SimConfig(
            dt_s=float(self.dt_s),
            decision_interval_s=float(self.decision_interval_s),
            on_mac="continue",
        )

    @property
    def updates(self) -> int:
        """PPO updates in the run."""
        return -(-self.episodes // self.episodes_per_update)

    def to_json(self) -> dict[str, Any]:
        """Plain-data form (without ``mixture`` when there is none, so that the configuration
        of a single-condition run reads as it did before mixtures existed)."""
        data = dataclasses.asdict(self)
        if self.mixture is None:
            del data["mixture"]
        else:  # the mixture replaces them: a config showing them would name values not used
            for name in MIXTURE_REPLACES:
                del data[name]
        for name in OPTIONAL_SELECTION:
            if data[name] == _OPTIONAL[name]:  # runs without them read as before the options
                del data[name]
        for name in ("value_warmup", "separate_critic", "ema_decay", *STEP_OPTIONS):
            if not getattr(self.ppo, name):  # runs without them read as before them
                del data["ppo"][name]
        if not self.reward.nmac_interval:  # runs without it read as before the option
            del data["reward"]["nmac_interval"]
        if self.init_model is None:
            del data["init_model"]
        else:  # which bytes the run started from (not read back: the checkpoint holds them)
            from deconflict.rl.warm_start import file_sha256, init_model_file

            data["init_model_sha256"] = file_sha256(init_model_file(self.init_model))
        return data

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> TrainConfig:
        """Inverse of :meth:`to_json`.

        Raises:
            InputError: not a training configuration (a key missing or unknown, a bad value).
        """
        try:
            data = dict(data)
            data.pop("init_model_sha256", None)
            data["ppo"] = PPOConfig(**data["ppo"])
            # Runs saved before the delay term learnt the paper's reward.
            data["reward"] = RewardWeights(**{"delay_penalty": 0.0, **data["reward"]})
            data.setdefault("pipeline", False)  # runs saved before the option: sequential
            data.setdefault("dt_s", 1.0)  # runs saved before the timing was an option
            data.setdefault("decision_interval_s", 5.0)
            if isinstance(data.get("capacity"), list):
                data["capacity"] = tuple(data["capacity"])
            if isinstance(data.get("mixture"), list | tuple):  # a tuple when not via JSON
                data["mixture"] = tuple(
                    c if isinstance(c, Condition) else Condition(**c) for c in data["mixture"]
                )
            for name in ("heldout_capacity", "selection_capacity"):
                if isinstance(data.get(name), list):
                    data[name] = tuple(data[name])
            return cls(**data)
        except InputError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(
                f"not a valid training configuration ({type(exc).__name__}: {exc})"
            ) from None

    @property
    def selection_seed(self) -> int:
        """Root seed of the selection tables (the set behind ``best.pt``)."""
        return self.seed + SELECTION_SEED_OFFSET

    @property
    def heldout_seed(self) -> int:
        """Root seed of the held-out tables (the set behind ``heldout.json``)."""
        return self.seed + HELDOUT_SEED_OFFSET

    @property
    def pool_per_condition(self) -> int:
        """Training tables of each mixture condition (``pool_size`` shared among them)."""
        return per_condition(self.pool_size, len(self.mixture or (None,)))

    @property
    def selection_per_condition(self) -> int:
        """Selection tables of each mixture condition (``eval_episodes`` shared among them),
        or of each selection capacity (``eval_episodes`` each)."""
        if self.selection_capacity is not None:
            return self.eval_episodes
        return per_condition(self.eval_episodes, len(self.mixture or (None,)))

    @property
    def selection_names(self) -> tuple[str, ...] | None:
        """Names of the selection set's conditions, each ``selection_per_condition`` tables in
        this order, when each is logged on its own (``eval.csv``); None: one set."""
        if self.mixture is not None:
            return tuple(c.name for c in self.mixture)
        if self.selection_capacity is not None:
            return tuple("no-DCB" if c is None else f"C={c}" for c in self.selection_capacity)
        return None

    def table_sets(self) -> dict[str, dict[str, Any]]:
        """The run's three table sets: each drawn as ``SeedSequence(root_seed).spawn(tables)``,
        from three different roots, so that no table is in two sets. With a mixture, condition
        k of the pool and of the selection set draws ``SeedSequence(root_seed).spawn(
        conditions)[k].spawn(per condition)``, and each held-out condition the same
        ``SeedSequence(root_seed).spawn(tables)`` (paired, as without a mixture)."""
        if self.mixture is not None:
            n = len(self.mixture)
            sets = self._single_table_sets()
            sets["pool"]["tables"] = n * self.pool_per_condition
            sets["pool"]["tables_per_condition"] = self.pool_per_condition
            sets["selection"]["tables"] = n * self.selection_per_condition
            sets["selection"]["tables_per_condition"] = self.selection_per_condition
            sets["heldout"]["tables_per_condition"] = self.heldout_episodes
            return sets
        sets = self._single_table_sets()
        if self.selection_capacity is not None:  # the same schedules at each capacity
            sets["selection"]["capacities"] = list(self.selection_capacity)
            sets["selection"]["tables"] = len(self.selection_capacity) * self.eval_episodes
            sets["selection"]["tables_per_condition"] = self.eval_episodes
        if self.selection_count != "intervals" or self.selection_cap is not None:
            score = f"NMAC {self.selection_count} per fh + 1e-3 LoWC per fh"
            if self.selection_cap is not None and self.selection_names is not None:
                first, rest = self.selection_names[0], ", ".join(self.selection_names[1:])
                score = (
                    f"{score} on the {rest} tables, among the updates with at most "
                    f"{self.selection_cap:g} NMAC {self.selection_count} per fh on the {first} "
                    f"tables ({CAP_OFFSET:g} + the score on all tables for the others)"
                )
            sets["selection"]["score"] = score
        return sets

    def _single_table_sets(self) -> dict[str, dict[str, Any]]:
        return {
            "pool": {"root_seed": self.seed, "tables": self.pool_size, "use": "training"},
            "selection": {
                "root_seed": self.selection_seed,
                "tables": self.eval_episodes,
                "use": "choosing best.pt (eval_* columns of log.csv)",
            },
            "heldout": {
                "root_seed": self.heldout_seed,
                "tables": self.heldout_episodes,
                "use": "the numbers reported for best.pt (heldout.json)",
            },
        }

    @property
    def capacities(self) -> tuple[int | None, ...]:
        """The training capacities as a tuple (one entry unless mixed)."""
        return self.capacity if isinstance(self.capacity, tuple) else (self.capacity,)


_DEFAULTS = {
    f.name: f.default for f in dataclasses.fields(TrainConfig) if f.name in MIXTURE_REPLACES
}
"""Defaults of :data:`MIXTURE_REPLACES` (a mixture run keeps them)."""
_OPTIONAL = {
    f.name: f.default for f in dataclasses.fields(TrainConfig) if f.name in OPTIONAL_SELECTION
}
"""Defaults of the selection options, left out of the saved configuration."""

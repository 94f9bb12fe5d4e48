"""Training over a mixture of conditions (``deconflict train --mixture FILE``).

A *condition* is where an episode's schedule table comes from: a network, a DCB capacity or
none, a demand level and a departure-time generator. A mixture is a list of weighted
conditions. Every training episode draws its condition with probability weight / total
(:func:`draw_conditions`, the run's seeded generator), then one of that condition's tables.

Batching: the episodes of one update fly in one simulator batch whatever their networks,
on the networks put side by side (:func:`~deconflict.airspace.union.side_by_side`); each
row uses only the routes of its own network, so it flies as it would alone.

The file (TOML): one ``[[condition]]`` table per entry, each key one value or a list; an
entry with lists stands for every combination, its weight split evenly among them::

    [[condition]]
    scenario = ["icm-paper-v1", "merges-v1", "crossings-v1"]
    capacity = [5, 7, 9, "none"]     # "none": no DCB (departure separation only)
    level = "high"                   # high, medium or low
    generator = "beta"               # beta, poisson, uniform, or od (the scenario's OD model)
    weight = 1.0                     # > 0; relative to the other entries
"""

from __future__ import annotations

import itertools
import math
import signal
import tomllib
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from deconflict.airspace.union import NetworkUnion
from deconflict.demand import DEMAND_LEVELS_S, GENERATORS, generate_schedule
from deconflict.demand.levels import GENERATOR_NAMES, OD_GENERATOR
from deconflict.demand.od import generate_od_schedule, scenario_od_model, scenario_od_model_path
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError, WorkerDied
from deconflict.sim import Episode
from deconflict.strategic import StrategicOptions, make_planner
from deconflict.threads import limit_threads

MIXTURE_KEYS = ("scenario", "capacity", "level", "generator", "weight")
"""Keys of a ``[[condition]]`` entry (``scenario`` is required, the rest have defaults)."""
MAX_CONDITIONS = 10_000
"""Most conditions a mixture may expand to."""


@dataclass(frozen=True)
class Condition:
    """One training condition of a mixture."""

    scenario: str
    """Scenario name or network file."""
    capacity: int | None
    """DCB capacity per window; None = no DCB (departure separation Δ only)."""
    level: str = "high"
    """Demand level (:data:`~deconflict.demand.DEMAND_LEVELS_S`)."""
    generator: str = "beta"
    """Departure-time generator (:data:`~deconflict.demand.GENERATORS`)."""
    weight: float = 1.0
    """Relative probability of the condition (> 0)."""

    def __post_init__(self) -> None:
        cap = self.capacity
        if cap is not None and (isinstance(cap, bool) or not isinstance(cap, int) or cap < 1):
            raise InputError(f"capacity must be an integer >= 1 or 'none' (got {cap!r})")
        if self.level not in DEMAND_LEVELS_S:
            raise InputError(
                f"unknown demand level '{self.level}': use one of {', '.join(DEMAND_LEVELS_S)}"
            )
        if self.generator not in GENERATORS and self.generator != OD_GENERATOR:
            raise InputError(
                f"unknown generator '{self.generator}': use one of {', '.join(GENERATOR_NAMES)}"
            )
        w = self.weight
        if isinstance(w, bool) or not isinstance(w, int | float) or not math.isfinite(w) or w <= 0:
            raise InputError(f"weight must be a number > 0 (got {w!r})")

    @property
    def name(self) -> str:
        """``icm-paper-v1 C=7 high beta`` or ``merges-v1 no-DCB low poisson``."""
        where = "no-DCB" if self.capacity is None else f"C={self.capacity}"
        return f"{Path(self.scenario).stem} {where} {self.level} {self.generator}"


def draw_conditions(rng: np.random.Generator, weights: np.ndarray, n: int) -> np.ndarray:
    """Condition index of each of ``n`` episodes: k with probability weights[k] / sum, (n,)."""
    p = np.asarray(weights, dtype=float)
    return rng.choice(p.size, size=n, p=p / p.sum())


def draw_picks(
    rng: np.random.Generator, weights: np.ndarray, per_condition: int, n: int
) -> np.ndarray:
    """Pool indices of ``n`` episodes: a condition each (:func:`draw_conditions`), then one of
    its ``per_condition`` tables uniformly (condition k holds pool entries k·per … k·per +
    per − 1), shape (n,) [int]."""
    cond = draw_conditions(rng, weights, n)
    return cond * per_condition + rng.integers(0, per_condition, n)


def per_condition(total: int, conditions: int) -> int:
    """Tables of each condition when a set of ``total`` tables is shared among them (at least
    one each)."""
    return max(1, -(-total // conditions))


def condition_tables(
    network: Any, cond: Condition, dcb_method: str, seq: np.random.SeedSequence, size: int
) -> list[Episode]:
    """``size`` tables of ``cond`` on ``network`` from ``seq.spawn(size)``, released by DCB
    at the condition's capacity with ``dcb_method`` (None: departure separation only)."""
    lam = DEMAND_LEVELS_S[cond.level]
    method = "separation" if cond.capacity is None else dcb_method
    planner = make_planner(method, StrategicOptions(capacity=cond.capacity))
    od = scenario_od_model(cond.scenario) if cond.generator == OD_GENERATOR else None
    out = []
    for child in seq.spawn(size):
        rng = np.random.default_rng(child)
        if od is not None:  # a day of the scenario's OD model (the level does not apply)
            sched = generate_od_schedule(od, network, rng, source=cond.scenario)
        else:
            sched = generate_schedule(network, rng, generator=cond.generator, interval_s=lam)
        out.append(Episode(sched, planner(sched, network).release_s))
    return out


def moved(episode: Episode, route_offset: int) -> Episode:
    """``episode`` with its route indices shifted into a union of networks."""
    s = episode.schedule
    sched = Schedule(
        s.flight_id, s.route + route_offset, s.scheduled_departure_s, s.cruise_speed_mps
    )
    return Episode(sched, episode.release_s)


def mixture_scenarios(conditions: tuple[Condition, ...]) -> list[str]:
    """The distinct scenarios of ``conditions``, in order of first use (the parts of the
    union the run flies)."""
    return list(dict.fromkeys(c.scenario for c in conditions))


def _condition_job(job: tuple[Any, Condition, str, np.random.SeedSequence, int]) -> list[Episode]:
    """:func:`condition_tables` of one job (a worker process's task)."""
    return condition_tables(*job)


def _table_worker() -> None:
    """A table worker's start: one thread, and Ctrl-C left to the parent, which stops it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    limit_threads()


_Job = TypeVar("_Job")
_Out = TypeVar("_Out")


class TableWorkerDied(WorkerDied):
    """A process planning a mixture's tables ended before its condition was planned."""


def in_table_workers(fn: Callable[[_Job], _Out], jobs: Sequence[_Job], workers: int) -> list[_Out]:
    """``[fn(job) for job in jobs]``, computed in ``workers`` spawned processes, in order.

    A worker that dies (killed, out of memory) raises :class:`TableWorkerDied` instead of
    leaving the command waiting for an answer that never comes (what ``multiprocessing.Pool``
    does). Leaving early (Ctrl-C, an error) terminates the workers at once."""
    pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_table_worker)
    try:
        out = list(pool.map(fn, jobs))
    except BaseException as exc:
        _terminate(pool)
        if isinstance(exc, BrokenProcessPool):
            raise TableWorkerDied(
                "a worker process planning the mixture's tables died (killed, or out of memory) "
                "before the tables were ready, so the command stopped. Run it again (a `train` "
                "run goes on from its folder); free memory first if the system killed it"
            ) from exc
        raise
    pool.shutdown()
    return out


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop ``pool``'s workers now: ``shutdown`` alone waits for the jobs they are running
    (Python 3.14's ``terminate_workers`` does this; until then the executor's process table)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def mixture_tables(
    union: NetworkUnion,
    conditions: tuple[Condition, ...],
    dcb_method: str,
    root_seed: int,
    per: int,
    workers: int = 1,
) -> list[Episode]:
    """``per`` tables of every condition, condition after condition, on ``union``'s routes:
    condition k draws ``SeedSequence(root_seed).spawn(len(conditions))[k].spawn(per)``.

    ``workers`` > 1 plans the conditions in that many worker processes: each condition has
    its own seed, so the tables are the same for any number of workers."""
    parts = mixture_scenarios(conditions)
    seqs = np.random.SeedSequence(root_seed).spawn(len(conditions))
    jobs = [
        (union.parts[parts.index(cond.scenario)], cond, dcb_method, seq, per)
        for cond, seq in zip(conditions, seqs, strict=True)
    ]
    if workers > 1:
        planned = in_table_workers(_condition_job, jobs, workers)
    else:
        planned = [_condition_job(job) for job in jobs]
    out: list[Episode] = []
    for cond, tables in zip(conditions, planned, strict=True):
        offset = union.route_offset[parts.index(cond.scenario)]
        out.extend(moved(e, offset) for e in tables)
    return out


# ---- the file ------------------------------------------------------------------------------
def _values(entry: dict[str, Any], key: str, default: Any, where: str, source: str) -> list[Any]:
    value = entry.get(key, default)
    values = value if isinstance(value, list) else [value]
    if not values:
        raise InputError(f"{where}: {key} is an empty list", source)
    return values


def _capacity(value: Any, where: str, source: str) -> int | None:
    if isinstance(value, str) and value.lower() == "none":
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(f"{where}: capacity {value!r} is not an integer >= 1 or 'none'", source)
    return value


def parse_mixture(data: dict[str, Any], source: str, known: Any) -> tuple[Condition, ...]:
    """The conditions of a parsed mixture file.

    Args:
        data: the parsed TOML.
        source: the file, for messages.
        known: ``known(scenario)`` raises :class:`InputError` for a network that does not
            exist (the caller's scenario loader).

    Raises:
        InputError: no ``[[condition]]``, an unknown key, network, capacity, level or
            generator, a weight that is not > 0, or one condition given twice; the message
            names the file and the entry.
    """
    entries = data.get("condition")
    extra = sorted(set(data) - {"condition"})
    if extra:
        raise InputError(f"unknown key '{extra[0]}': a mixture has [[condition]] tables", source)
    if (
        not isinstance(entries, list)
        or not entries
        or not all(isinstance(e, dict) for e in entries)
    ):
        raise InputError("no [[condition]] tables: give at least one condition", source)
    out: list[Condition] = []
    for k, entry in enumerate(entries):
        where = f"condition {k + 1}"
        unknown = sorted(set(entry) - set(MIXTURE_KEYS))
        if unknown:
            raise InputError(
                f"{where}: unknown key '{unknown[0]}' (keys: {', '.join(MIXTURE_KEYS)})", source
            )
        if "scenario" not in entry:
            raise InputError(f"{where}: give its scenario (a network name or file)", source)
        weight = entry.get("weight", 1.0)
        if isinstance(weight, bool) or not isinstance(weight, int | float) or not weight > 0:
            raise InputError(f"{where}: weight must be a number > 0 (got {weight!r})", source)
        if not math.isfinite(weight):
            raise InputError(f"{where}: weight must be finite (got {weight!r})", source)
        scenarios = _values(entry, "scenario", None, where, source)
        for name in scenarios:
            if not isinstance(name, str):
                raise InputError(f"{where}: scenario {name!r} is not a name or a file", source)
            try:
                known(name)
            except InputError as exc:
                raise InputError(f"{where}: {exc}", source) from None
        caps = _values(entry, "capacity", 10, where, source)
        caps = [_capacity(c, where, source) for c in caps]
        combos = list(
            itertools.product(
                scenarios,
                caps,
                _values(entry, "level", "high", where, source),
                _values(entry, "generator", "beta", where, source),
            )
        )
        for scenario, cap, level, gen in combos:
            try:
                out.append(Condition(scenario, cap, level, gen, float(weight) / len(combos)))
                if gen == OD_GENERATOR:  # the network must carry an OD model
                    scenario_od_model_path(scenario)
            except InputError as exc:
                raise InputError(f"{where}: {exc}", source) from None
        if len(out) > MAX_CONDITIONS:
            raise InputError(f"more than {MAX_CONDITIONS} conditions", source)
    names = [c.name for c in out]
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice is not None:
        raise InputError(f"condition '{twice}' is given twice: give each condition once", source)
    return tuple(out)


def load_mixture(path: Path, known: Any) -> tuple[Condition, ...]:
    """The conditions of the mixture file at ``path`` (:func:`parse_mixture`)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the mixture file ({exc})", str(path)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not a valid TOML file: {exc}", str(path)) from None
    return parse_mixture(data, str(path), known)


# ---- what a mixture run logs ---------------------------------------------------------------
def episode_rows(
    update: int, picks: np.ndarray, conditions: tuple[Condition, ...], per: int
) -> list[dict[str, Any]]:
    """Rows of ``episodes.csv`` for one update: each episode's condition and table."""
    return [
        {
            "update": update,
            "episode": i,
            "condition": int(p) // per,
            "name": conditions[int(p) // per].name,
            "table": int(p) % per,
        }
        for i, p in enumerate(picks)
    ]


def condition_eval_rows(
    update: int, table: Any, names: tuple[str, ...], per: int, encounters: bool = False
) -> list[dict[str, Any]]:
    """Rows of ``eval.csv`` for one evaluation: NMAC and LoWC per flight hour and the mean
    airborne delay of each condition's selection tables.

    Args:
        update: the update after which the evaluation ran (its row of ``log.csv``).
        table: the per-episode table (:func:`~deconflict.metrics.episode_table`) of the
            selection set, ``per`` episodes per condition in condition order, with a
            ``airborne_delay_s`` column of per-episode means.
        names: each condition's name, in order.
        per: selection tables per condition.
        encounters: add ``nmac_encounters_per_fh`` (entries into 150 m per flight hour).
    """
    rows = []
    for k, name in enumerate(names):
        part = table.iloc[k * per : (k + 1) * per]
        fh = float(part["flight_hours"].sum())
        row = {
            "update": update,
            "condition": k,
            "name": name,
            "episodes": per,
            "nmac_per_fh": float(part["nmac_pair_steps"].sum()) / fh,
            "lowc_per_fh": float(part["lowc_pair_steps"].sum()) / fh,
            "airborne_delay_s": float(part["airborne_delay_s"].mean()),
        }
        if encounters:
            row["nmac_encounters_per_fh"] = float(part["nmac_encounters"].sum()) / fh
        rows.append(row)
    return rows

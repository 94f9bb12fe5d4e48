"""The schedule tables a training run learns from and selects with: the pool and the
selection set, for one condition or for a mixture (:mod:`deconflict.rl.mixture`)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from deconflict.airspace import Network
from deconflict.airspace.union import NetworkUnion
from deconflict.demand import generate_schedule, resolve_interval_s
from deconflict.rl.mixture import mixture_tables
from deconflict.rl.train_config import TrainConfig
from deconflict.sim import Episode
from deconflict.strategic import StrategicOptions, make_planner


def schedules(network: Network, cfg: TrainConfig, root_seed: int, size: int) -> list[Any]:
    """``size`` schedules of the run's demand level, one from each child of
    ``SeedSequence(root_seed).spawn(size)``."""
    lam = resolve_interval_s(cfg.level, None)
    return [
        generate_schedule(network, np.random.default_rng(seq), interval_s=lam)
        for seq in np.random.SeedSequence(root_seed).spawn(size)
    ]


def planner_of(cfg: TrainConfig, capacity: int | None) -> Any:
    """The run's DCB planner at ``capacity`` (None: departure separation Δ only)."""
    method = "separation" if capacity is None else cfg.dcb_method
    return make_planner(method, StrategicOptions(capacity=capacity))


def build_pool(network: Network, cfg: TrainConfig, seed: int, size: int) -> list[Episode]:
    """Schedule tables with cruise speeds, released by the DCB planner (or Δ only); with
    mixed training capacities, table k uses capacity k mod their number."""
    planners = [planner_of(cfg, c) for c in cfg.capacities]
    return [
        Episode(sched, planners[k % len(planners)](sched, network).release_s)
        for k, sched in enumerate(schedules(network, cfg, seed, size))
    ]


def paired_tables(
    network: Network,
    cfg: TrainConfig,
    root_seed: int,
    size: int,
    capacities: tuple[int | None, ...],
) -> list[Episode]:
    """:func:`schedules` from ``root_seed``, each released by the run's planner at every one
    of ``capacities``: capacity k's tables are entries k·size … k·size + size − 1, the same
    schedules for every capacity."""
    days = schedules(network, cfg, root_seed, size)
    out = []
    for capacity in capacities:
        planner = planner_of(cfg, capacity)
        out += [Episode(sched, planner(sched, network).release_s) for sched in days]
    return out


def run_tables(cfg: TrainConfig, union: NetworkUnion) -> tuple[list[Episode], list[Episode]]:
    """(training pool, selection set) of a run flying on ``union``: without a mixture
    :func:`build_pool` from the pool's and the selection's root seeds (with
    ``selection_capacity``, :func:`paired_tables` for the selection); with one, each
    condition's tables after the other's, on the networks side by side."""
    if cfg.mixture is None:
        pool = build_pool(union.network, cfg, cfg.seed, cfg.pool_size)
        if cfg.selection_capacity is None:
            return pool, build_pool(union.network, cfg, cfg.selection_seed, cfg.eval_episodes)
        caps = cfg.selection_capacity
        return pool, paired_tables(union.network, cfg, cfg.selection_seed, cfg.eval_episodes, caps)
    mix = cfg.mixture
    with_dcb = sum(c.capacity is not None for c in mix)

    def tables(seed: int, per: int) -> list[Episode]:
        workers = table_workers(with_dcb * per)
        return mixture_tables(union, mix, cfg.dcb_method, seed, per, workers)

    return tables(cfg.seed, cfg.pool_per_condition), tables(
        cfg.selection_seed, cfg.selection_per_condition
    )


PARALLEL_TABLES = 200
"""A mixture's pool (or selection set) with at least this many tables to plan with DCB is
built in two worker processes (``marl-wide``'s pool plans 400, in about a minute alone);
smaller sets are planned in this process, where starting workers would cost more than they
save."""


def table_workers(planned: int) -> int:
    """Processes that build a mixture's tables when ``planned`` of them need a DCB plan: two
    when there are at least :data:`PARALLEL_TABLES` and two CPUs, else one."""
    return min(2, os.cpu_count() or 1) if planned >= PARALLEL_TABLES else 1

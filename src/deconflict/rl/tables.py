"""The schedule tables a training run learns from and selects with: the pool and the
selection set, for one condition or for a mixture (:mod:`deconflict.rl.mixture`)."""

from __future__ import annotations

import numpy as np

from deconflict.airspace import Network
from deconflict.airspace.union import NetworkUnion
from deconflict.demand import generate_schedule, resolve_interval_s
from deconflict.rl.mixture import mixture_tables
from deconflict.rl.train_config import TrainConfig
from deconflict.sim import Episode
from deconflict.strategic import StrategicOptions, make_planner


def build_pool(network: Network, cfg: TrainConfig, seed: int, size: int) -> list[Episode]:
    """Schedule tables with cruise speeds, released by the DCB planner (or Δ only)."""
    lam = resolve_interval_s(cfg.level, None)
    planners = [
        make_planner("separation" if c is None else cfg.dcb_method, StrategicOptions(capacity=c))
        for c in cfg.capacities
    ]
    pool = []
    for k, seq in enumerate(np.random.SeedSequence(seed).spawn(size)):
        sched = generate_schedule(network, np.random.default_rng(seq), interval_s=lam)
        planner = planners[k % len(planners)]
        pool.append(Episode(sched, planner(sched, network).release_s))
    return pool


def paired_tables(
    network: Network,
    cfg: TrainConfig,
    root_seed: int,
    size: int,
    capacities: tuple[int | None, ...],
) -> list[Episode]:
    """``size`` schedules of the run's demand level from ``root_seed`` (children
    ``SeedSequence(root_seed).spawn(size)``), each released by DCB at every one of
    ``capacities`` with the run's planner (None: departure separation Δ only): capacity k's
    tables are entries k·size … k·size + size − 1, the same schedules for every capacity."""
    lam = resolve_interval_s(cfg.level, None)
    schedules = [
        generate_schedule(network, np.random.default_rng(seq), interval_s=lam)
        for seq in np.random.SeedSequence(root_seed).spawn(size)
    ]
    out = []
    for capacity in capacities:
        method = "separation" if capacity is None else cfg.dcb_method
        planner = make_planner(method, StrategicOptions(capacity=capacity))
        out += [Episode(sched, planner(sched, network).release_s) for sched in schedules]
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
    mix, method = cfg.mixture, cfg.dcb_method
    return (
        mixture_tables(union, mix, method, cfg.seed, cfg.pool_per_condition),
        mixture_tables(union, mix, method, cfg.selection_seed, cfg.selection_per_condition),
    )

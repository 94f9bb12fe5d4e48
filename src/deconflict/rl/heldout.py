"""Honest evaluation of a training run: the chosen update flown on held-out tables.

A run draws three disjoint sets of schedule tables, each from its own root seed
(:meth:`~deconflict.rl.train_config.TrainConfig.table_sets`): the training *pool*, the
*selection* tables on which every ``eval_every`` updates the greedy policy is scored and
the best update kept, and the *held-out* tables, flown once at the end by that best
update and by no intervention. Only the held-out numbers are reported (``heldout.json``):
they took no part in choosing the update. They are measured as ``simulate`` measures,
on the default basis (a collision ends both flights), with the scenario's P(MAC|NMAC).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from deconflict.airspace import Network, load_scenario
from deconflict.airspace.scenarios import safety_constants_path
from deconflict.folders import atomic_write_text
from deconflict.metrics import episode_table, event_table, flight_table, risk_ratio, summarize
from deconflict.metrics.basis import get_basis, resolve_mac_model
from deconflict.metrics.tables import result_samples
from deconflict.rl.mixture import condition_tables, mixture_scenarios
from deconflict.rl.model import MarlHook, MarlPolicy, PolicySpec, load_model
from deconflict.rl.network import AttentionActorCritic
from deconflict.rl.stability import stability
from deconflict.rl.tables import paired_tables
from deconflict.rl.train_config import TrainConfig
from deconflict.sim import Episode, Simulator
from deconflict.tactical.detection import IntruderDetector

REPORTED = (
    "mac_est_per_100k_fh",
    "mac_est_upper95_per_100k_fh",
    "tls_verdict",
    "nmac_per_fh",
    "lowc_per_fh",
    "airborne_delay_s",
    "ground_delay_s",
    "unfinished_flights",
)
"""Summary values kept per method and held-out condition."""


def tables(
    network: Network, cfg: TrainConfig, root_seed: int, size: int, capacity: int | None
) -> list[Episode]:
    """``size`` schedule tables of the run's demand level from ``root_seed`` (children
    ``SeedSequence(root_seed).spawn(size)``), released by DCB at ``capacity`` with the run's
    planner (None: departure separation Δ only)."""
    return paired_tables(network, cfg, root_seed, size, (capacity,))


def _plain(value: Any) -> Any:
    """JSON-ready: NaN and numpy scalars as None and Python numbers."""
    if isinstance(value, str):
        return value
    value = float(value)
    return None if math.isnan(value) else value


def heldout_report(
    net: AttentionActorCritic, spec: PolicySpec, cfg: TrainConfig, network: Network
) -> dict[str, Any]:
    """The held-out numbers of ``net`` (the chosen update) and of no intervention, for each
    of ``cfg.heldout_capacity`` at the run's demand level, on ``cfg.heldout_episodes``
    tables; the same tables for every condition and both methods (paired). With a mixture,
    each of its conditions instead, on its own network (``network`` is then unused)."""
    net.eval()
    conditions = []
    if cfg.mixture is None:
        for capacity in cfg.heldout_capacity:
            episodes = tables(network, cfg, cfg.heldout_seed, cfg.heldout_episodes, capacity)
            out: dict[str, Any] = {"capacity": capacity, "level": cfg.level}
            out["dcb_method"] = "none" if capacity is None else cfg.dcb_method
            conditions.append(_flown(out, net, spec, cfg, network, cfg.scenario, episodes))
        return {"tables": cfg.table_sets(), "conditions": conditions}
    networks = {name: load_scenario(name) for name in mixture_scenarios(cfg.mixture)}
    for cond in cfg.mixture:
        seq = np.random.SeedSequence(cfg.heldout_seed)
        where = networks[cond.scenario]
        episodes = condition_tables(where, cond, cfg.dcb_method, seq, cfg.heldout_episodes)
        out = {"name": cond.name, "scenario": cond.scenario, "generator": cond.generator}
        out.update({"weight": cond.weight, "capacity": cond.capacity, "level": cond.level})
        out["dcb_method"] = "none" if cond.capacity is None else cfg.dcb_method
        conditions.append(_flown(out, net, spec, cfg, where, cond.scenario, episodes))
    return {"tables": cfg.table_sets(), "conditions": conditions}


def _flown(
    out: dict[str, Any],
    net: AttentionActorCritic,
    spec: PolicySpec,
    cfg: TrainConfig,
    network: Network,
    scenario: str,
    episodes: list[Episode],
) -> dict[str, Any]:
    """``out`` with the summaries of ``net`` and of no intervention on ``episodes``."""
    sim = dataclasses.replace(cfg.sim_config(), on_mac=get_basis("default").on_mac)
    simulator = Simulator(network, sim)
    basis = get_basis("default")
    mac = resolve_mac_model(
        None,
        basis,
        network.name,
        safety_constants_path(scenario),
        fallback=safety_constants_path("icm-paper-v1"),
    )
    detector = IntruderDetector(network, spec.detection, spec.range_m, spec.k_max)
    mac_est = {}
    for name, hooks in (
        ("marl", [MarlHook(MarlPolicy(net, spec), detector, network.aircraft, "max")]),
        ("none", []),
    ):
        result = simulator.run(episodes, hooks)
        table = episode_table(
            flight_table(result, network),
            event_table(result),
            sim.steps_per_decision,
            len(episodes),
            samples=result_samples(result),
        )
        summary = summarize(table, mac, basis)
        out[name] = {k: _plain(summary[k]) for k in REPORTED}
        mac_est[name] = float(summary["mac_est_per_100k_fh"])
    out["risk_ratio"] = _plain(risk_ratio(mac_est["marl"], mac_est["none"]))
    return out


def write_heldout(
    out: Path, cfg: TrainConfig, network: Network, best_score: float
) -> dict[str, Any]:
    """``out/heldout.json``: ``best.pt`` of the run in ``out`` and no intervention on the
    held-out tables (:func:`heldout_report`), with the update chosen, its selection score
    and the run's no-collapse summary (:func:`~deconflict.rl.stability.stability`)."""
    net, spec, extra = load_model(out / "best.pt")
    chosen = int(extra["update"])
    report = {
        "model": "best.pt",
        "chosen_after_updates": chosen,
        "chosen_after_episodes": chosen * cfg.episodes_per_update,
        "selection_score": best_score,
        "stability": stability(pd.read_csv(out / "log.csv")),
        **heldout_report(net, spec, cfg, network),
    }
    atomic_write_text(out / "heldout.json", json.dumps(report, indent=2) + "\n")
    return report

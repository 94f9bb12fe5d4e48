"""Tidy tables from a simulation result: one row per flight, per separation event, per episode."""

from __future__ import annotations

import numpy as np
import pandas as pd

from deconflict.airspace.network import Network
from deconflict.sim.separation import LEVELS
from deconflict.sim.simulator import SimResult
from deconflict.units import KT_TO_MPS


def flight_ids(result: SimResult) -> np.ndarray:
    """Flight id of every slot, (batch, n_max) [object]; padding slots hold ``None``."""
    ids = np.full(result.state.shape, None, dtype=object)
    for b, ep in enumerate(result.episodes):  # one row per episode, not per flight
        ids[b, : len(ep.schedule)] = ep.schedule.flight_id
    return ids


def flight_table(result: SimResult, network: Network, episode_offset: int = 0) -> pd.DataFrame:
    """One row per flight: times [s], delays [s], alerts and commands.

    Airborne time runs from departure to arrival, to the collision for a flight
    that collided (``collided``), or to the cut for one still in the air when the
    episode was cut; ``arrived`` says which flights finished. Airborne delay is
    undefined (NaN) for a collided flight, so delay means are over the flights
    that did not collide. ``paper_airborne_time_s`` ends where the paper basis'
    flight hours end (SPEC §3.1), or earlier at a collision or the cut.
    """
    st = result.state
    b, n = np.nonzero(st.exists)
    depart = st.depart_s[b, n]
    arrive = st.arrive_s[b, n]
    collide = st.collide_s[b, n]
    collided = ~np.isnan(collide)
    end = np.where(np.isnan(arrive), np.where(collided, collide, result.end_s), arrive)
    airborne = np.where(np.isnan(depart), 0.0, end - depart)
    mark = st.mark_s[b, n]
    paper_end = np.where(np.isnan(mark), end, np.minimum(mark, end))
    paper_airborne = np.where(np.isnan(depart), 0.0, paper_end - depart)
    nominal = result.route_length_m[b, n] / st.cruise_mps[b, n]
    delay = np.round(np.maximum(0.0, airborne - nominal), 6)
    ids = flight_ids(result)[b, n]
    return pd.DataFrame(
        {
            "episode": b + episode_offset,
            "flight_index": n,
            "flight_id": ids,
            "route": np.asarray(network.route_ids, dtype=object)[st.route[b, n]],
            "cruise_speed_kt": st.cruise_mps[b, n] / KT_TO_MPS,
            "scheduled_departure_s": st.scheduled_s[b, n],
            "release_s": st.release_s[b, n],
            "departure_s": depart,
            "arrival_s": arrive,
            "arrived": ~np.isnan(arrive),
            "collided": collided,
            "collision_s": collide,
            "airborne_time_s": airborne,
            "paper_airborne_time_s": paper_airborne,
            "nominal_flight_time_s": nominal,
            # Clamped at 0 and rounded to µs: with no intervention A_f = T_f up to float error.
            "ground_delay_s": np.round(
                np.maximum(0.0, st.release_s[b, n] - st.scheduled_s[b, n]), 6
            ),
            "airborne_delay_s": np.where(collided, np.nan, delay),
            "alerts": st.alerts[b, n],
            "commands": st.commands[b, n],
        }
    )


def event_table(result: SimResult, episode_offset: int = 0) -> pd.DataFrame:
    """The separation-event log: one row per (pair, level, encounter), sorted by episode,
    first step, flight indices and level (largest threshold first).

    The rows are put in order before the columns are built, and the frame takes the built
    columns without copying them, so a long log is held once beside the simulator's, not
    three times (frame, sorted frame) — a city day has millions of events.
    """
    ev = result.events
    dt = result.config.dt_s
    names = np.asarray(LEVELS, dtype=object)
    thresholds = np.asarray(result.config.thresholds_m)
    level = ev["level"]
    threshold = thresholds[level] if level.size else np.zeros(0)
    order = np.lexsort(
        (-threshold, ev["flight_b"], ev["flight_a"], ev["first_step"], ev["episode"])
    )
    b = ev["episode"][order]
    index_a, index_b = ev["flight_a"][order], ev["flight_b"][order]
    level = level[order]
    ids = flight_ids(result)
    first, last = ev["first_step"][order], ev["last_step"][order]
    columns = {
        "episode": b + episode_offset,
        "flight_a": ids[b, index_a],
        "flight_b": ids[b, index_b],
        "index_a": index_a,
        "index_b": index_b,
        "level": names[level] if b.size else np.zeros(0, dtype=object),
        "threshold_m": threshold[order],
        "first_step": first,
        "last_step": last,
        "start_s": first * dt,
        "end_s": (last + 1) * dt,
        "min_distance_m": ev["min_distance_m"][order],
        "t_min_s": ev["t_min_s"][order],
    }
    return pd.DataFrame(columns, copy=False)


def paper_counts(events: pd.DataFrame, steps_per_decision: int) -> pd.DataFrame:
    """Paper-convention counts: pairs inside a threshold, once per decision interval.

    A pair counts once in every decision interval (``steps_per_decision``
    steps) during which it is inside the threshold at any time (exactly, not
    sampled). Returns one row per (episode, level) with column ``pair_steps``.
    """
    if events.empty:
        return pd.DataFrame(columns=["episode", "level", "pair_steps"])
    first = events["first_step"].to_numpy() // steps_per_decision
    last = events["last_step"].to_numpy() // steps_per_decision
    span = last - first + 1
    row = np.repeat(np.arange(len(events)), span)
    interval = first[row] + (np.arange(row.size) - np.repeat(np.cumsum(span) - span, span))
    expanded = pd.DataFrame(
        {
            "episode": events["episode"].to_numpy()[row],
            "index_a": events["index_a"].to_numpy()[row],
            "index_b": events["index_b"].to_numpy()[row],
            "level": events["level"].to_numpy()[row],
            "interval": interval,
        }
    ).drop_duplicates()
    return expanded.groupby(["episode", "level"]).size().rename("pair_steps").reset_index()


def episode_table(
    flights: pd.DataFrame,
    events: pd.DataFrame,
    steps_per_decision: int,
    episodes: int,
    episode_offset: int = 0,
    samples: dict[str, np.ndarray] | None = None,
) -> pd.DataFrame:
    """One row per episode: flights, flight hours, counts on every basis, delays, alerts.

    Counts per level: ``*_pair_steps`` (pair inside at any time of a decision
    interval), ``*_encounters`` (entries into the threshold), and, from
    ``samples`` (:attr:`SimResult.samples_decision` as ``"decision"``,
    :attr:`SimResult.samples_1s` as ``"1s"``, each (episodes, levels)), the pairs
    inside at the decision instants (``*_samples``) and at whole seconds
    (``*_samples_1s``); without ``samples`` those columns are 0.
    """
    idx = pd.RangeIndex(episode_offset, episode_offset + episodes, name="episode")
    by = flights.groupby("episode")
    table = pd.DataFrame(index=idx)
    table["flights"] = by.size().reindex(idx, fill_value=0)
    table["flight_hours"] = (by["airborne_time_s"].sum() / 3600.0).reindex(idx, fill_value=0.0)
    table["paper_flight_hours"] = (by["paper_airborne_time_s"].sum() / 3600.0).reindex(
        idx, fill_value=0.0
    )
    collided = by["collided"].sum().reindex(idx, fill_value=0).astype(np.int64)
    unfinished = by["arrived"].size() - by["arrived"].sum()
    table["unfinished_flights"] = (unfinished.reindex(idx, fill_value=0) - collided).astype(
        np.int64
    )
    table["collided_flights"] = collided
    counts = paper_counts(events, steps_per_decision)
    encounters = events.groupby(["episode", "level"]).size() if not events.empty else None
    for level in LEVELS:
        steps = counts[counts["level"] == level].set_index("episode")["pair_steps"]
        table[f"{level}_pair_steps"] = steps.reindex(idx, fill_value=0).astype(np.int64)
        if encounters is not None and level in encounters.index.get_level_values("level"):
            enc = encounters.xs(level, level="level")
        else:
            enc = pd.Series(dtype=np.int64)
        table[f"{level}_encounters"] = enc.reindex(idx, fill_value=0).astype(np.int64)
    for suffix, key in (("samples", "decision"), ("samples_1s", "1s")):
        counts_at = samples.get(key) if samples is not None else None
        for k, level in enumerate(LEVELS):
            table[f"{level}_{suffix}"] = (
                np.asarray(counts_at[:, k], dtype=np.int64) if counts_at is not None else 0
            )
    table["ground_delay_s"] = by["ground_delay_s"].mean().reindex(idx)
    table["airborne_delay_s"] = by["airborne_delay_s"].mean().reindex(idx)
    table["alerts_per_flight"] = by["alerts"].mean().reindex(idx)
    table["commands_per_flight"] = by["commands"].mean().reindex(idx)
    return table.reset_index()


def result_samples(result: SimResult) -> dict[str, np.ndarray]:
    """The sampled-instant counts of a result, as :func:`episode_table` takes them."""
    out = {}
    if result.samples_decision is not None:
        out["decision"] = result.samples_decision
    if result.samples_1s is not None:
        out["1s"] = result.samples_1s
    return out

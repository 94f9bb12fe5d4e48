"""A Monte Carlo study flown in BlueSky: the same episodes, seeds and hooks as ours.

:func:`run_in_bluesky` takes the :class:`~deconflict.experiments.montecarlo.MonteCarloSpec`
that :meth:`~deconflict.experiments.experiment.ExperimentConfig.build` makes for our engine
and flies each of its episodes in BlueSky (:mod:`deconflict.bluesky.driver`): episode k is
built from child k of the root seed exactly as :func:`~deconflict.experiments.montecarlo.\
iter_batches` builds it, so both engines fly the same demand tables, releases and cruise
speeds, and their tables line up row for row.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import pandas as pd

from deconflict.bluesky.driver import BlueSkyOptions, fly_episode
from deconflict.bluesky.geo import GeoFrame
from deconflict.bluesky.session import Session
from deconflict.experiments.montecarlo import (
    MonteCarloResult,
    MonteCarloSpec,
    build_episode,
    episode_seeds,
)
from deconflict.metrics.tables import episode_table, event_table, flight_table, result_samples


def run_in_bluesky(
    spec: MonteCarloSpec,
    frame: GeoFrame,
    options: BlueSkyOptions,
    session: Session | None = None,
    on_episode: Callable[[int], None] | None = None,
) -> MonteCarloResult:
    """Fly every episode of ``spec`` in BlueSky; the tables of
    :func:`~deconflict.experiments.montecarlo.run_monte_carlo`, counted on BlueSky's
    trajectories (event steps are BlueSky steps of ``options.dt_s``)."""
    session = session or Session()
    sim = dataclasses.replace(spec.sim, dt_s=options.dt_s)
    seeds = episode_seeds(spec.seed, spec.runs, spec.first_run)
    flights, events, episodes = [], [], []
    steps = 0
    for k, seq in enumerate(seeds):
        number = spec.first_run + k
        episode = build_episode(spec, seq)
        hooks = spec.hooks([episode], [seq]) if spec.hooks else ()
        result = fly_episode(session, spec.network, sim, episode, frame, options, hooks)
        f = flight_table(result, spec.network, episode_offset=number)
        e = event_table(result, episode_offset=number)
        table = episode_table(
            f, e, sim.steps_per_decision, 1, episode_offset=number, samples=result_samples(result)
        )
        table.insert(1, "seed_entropy", [str(seq.entropy)])
        table.insert(2, "seed_spawn_key", [seq.spawn_key[-1]])
        flights.append(f)
        events.append(e)
        episodes.append(table)
        steps += result.airborne_steps
        if on_episode is not None:
            on_episode(number)
    return MonteCarloResult(
        flights=pd.concat(flights, ignore_index=True),
        events=pd.concat(events, ignore_index=True),
        episodes=pd.concat(episodes, ignore_index=True),
        airborne_steps=steps,
    )

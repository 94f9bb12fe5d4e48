"""Streaming Monte Carlo: the batches' tables go to the caller and are not kept."""

from __future__ import annotations

import pandas as pd

from deconflict.airspace import load_scenario
from deconflict.experiments.montecarlo import BatchOutput, MonteCarloSpec, run_monte_carlo


def test_streamed_study_keeps_only_the_episode_rows_and_hands_over_every_table():
    spec = MonteCarloSpec(network=load_scenario("icm-paper-v1"), runs=5, batch_size=2)
    kept = run_monte_carlo(spec)
    seen: list[BatchOutput] = []
    streamed = run_monte_carlo(spec, seen.append, keep_tables=False)
    assert streamed.flights.empty and streamed.events.empty and not streamed.trajectories
    assert [b.first_episode for b in seen] == [0, 2, 4]
    pd.testing.assert_frame_equal(streamed.episodes, kept.episodes)
    assert streamed.airborne_steps == kept.airborne_steps
    for name in ("flights", "events"):
        handed = pd.concat([getattr(b, name) for b in seen], ignore_index=True)
        pd.testing.assert_frame_equal(handed, getattr(kept, name))
    assert len(kept.flights) == 5 * 30 and len(kept.events) > 0

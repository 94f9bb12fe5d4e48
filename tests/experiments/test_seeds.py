"""Run k of every configuration uses child k of the root seed, whatever the chunking."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from deconflict.experiments.config import RunConfig
from deconflict.experiments.montecarlo import episode_seeds
from deconflict.experiments.runner import SerialBackend, plan_tasks
from tests.experiments.helpers import CONFIGS, CountingBackend, grid, stored


@pytest.mark.parametrize("seed, n, first", [(0, 5, 0), (7, 3, 4), (123456789, 2, 10)])
def test_episode_seeds_are_the_children_of_the_root_seed(seed, n, first):
    seeds = episode_seeds(seed, n, first)
    children = np.random.SeedSequence(seed).spawn(first + n + 3)
    assert len(seeds) == n
    for k, s in enumerate(seeds):
        child = children[first + k]
        assert s.entropy == child.entropy
        assert s.spawn_key == child.spawn_key == (first + k,)
        np.testing.assert_array_equal(s.generate_state(4), child.generate_state(4))
        np.testing.assert_array_equal(
            np.random.default_rng(s).random(5), np.random.default_rng(child).random(5)
        )


def test_episode_seeds_do_not_depend_on_the_split():
    whole = episode_seeds(3, 6)
    parts = episode_seeds(3, 2) + episode_seeds(3, 3, first=2) + episode_seeds(3, 1, first=5)
    assert [s.generate_state(2).tolist() for s in whole] == [
        s.generate_state(2).tolist() for s in parts
    ]


def test_plan_tasks_cuts_each_configuration_into_chunks():
    tasks = plan_tasks(CONFIGS[:2], runs=5, seed=9, chunk=2)
    assert [(t.config, t.first_run, t.runs, t.seed) for t in tasks] == [
        (CONFIGS[0], 0, 2, 9),
        (CONFIGS[0], 2, 2, 9),
        (CONFIGS[0], 4, 1, 9),
        (CONFIGS[1], 0, 2, 9),
        (CONFIGS[1], 2, 2, 9),
        (CONFIGS[1], 4, 1, 9),
    ]
    assert tasks[1].name == "no intervention, high demand, runs 2-3 (root seed 9)"


def test_chunk_size_does_not_change_the_table(tmp_path):
    configs = [*CONFIGS, RunConfig(tactical="marl")]
    by2, by4 = CountingBackend(), CountingBackend()
    a = grid(tmp_path / "a.csv", by2, configs, runs=4, seed=5, chunk=2)
    b = grid(tmp_path / "b.csv", by4, configs, runs=4, seed=5, chunk=4)
    assert len(by2.tasks) == 2 * len(configs) and len(by4.tasks) == len(configs)
    assert a.computed_runs == b.computed_runs == 4 * len(configs)
    ta, tb = stored(tmp_path / "a.csv", configs, 4, 5), stored(tmp_path / "b.csv", configs, 4, 5)
    assert len(ta) == 4 * len(configs)
    pd.testing.assert_frame_equal(ta, tb)
    pd.testing.assert_frame_equal(a.episodes, ta)
    # Run k carries child k of the root seed, and the methods fly the same demand.
    assert ta["seed_spawn_key"].tolist() == ta["run"].tolist() == [0, 1, 2, 3] * len(configs)
    assert set(ta["root_seed"]) == {5}
    # Common random numbers: without DCB, no intervention and rule-based release the same
    # demand, so their ground delays agree run by run (and differ between runs).
    none = ta[ta["config"] == CONFIGS[0].key]["ground_delay_s"].to_numpy()
    rule = ta[ta["config"] == CONFIGS[1].key]["ground_delay_s"].to_numpy()
    np.testing.assert_array_equal(none, rule)
    assert len(set(none)) > 1


def test_other_seed_other_table(tmp_path):
    a = grid(tmp_path / "a.csv", SerialBackend(), CONFIGS[:1], runs=3, seed=0)
    b = grid(tmp_path / "b.csv", SerialBackend(), CONFIGS[:1], runs=3, seed=1)
    assert not a.episodes["ground_delay_s"].equals(b.episodes["ground_delay_s"])

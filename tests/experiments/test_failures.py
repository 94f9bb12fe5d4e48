"""A task that crashes is reported with its configuration and seed; the others are kept."""

from __future__ import annotations

import pandas as pd

from deconflict.experiments.config import RunConfig
from deconflict.experiments.runner import (
    EpisodeStore,
    SerialBackend,
    Task,
    run_grid,
    run_task_safely,
)
from tests.experiments.helpers import CONFIGS, CountingBackend


def corrupt_model(tmp_path) -> str:
    path = tmp_path / "broken.pt"
    path.write_bytes(b"this is not a torch file")
    return str(path)


def test_crashing_configuration_is_reported_and_the_rest_kept(tmp_path):
    bad = RunConfig(tactical="marl", model=corrupt_model(tmp_path))
    good = CONFIGS[0]
    store = EpisodeStore(tmp_path / "episodes.csv")
    result = run_grid([bad, good], 4, 3, store, SerialBackend(), chunk=2)

    assert [
        (f.task.config, f.task.first_run, f.task.runs, f.task.seed) for f in result.failures
    ] == [(bad, 0, 2, 3), (bad, 2, 2, 3)]
    failure = result.failures[0]
    assert failure.task.name == "MARL, high demand, runs 0-1 (root seed 3)"
    assert failure.episodes is None
    first_line = failure.error.splitlines()[0]
    assert "not a readable model file" in first_line and "broken.pt" in first_line
    assert "Traceback" in failure.error  # the full story is kept for failures.json
    assert result.computed_runs == 4 and result.reused_runs == 0

    # The good configuration's rows are in the store, the bad one's are not.
    table = store.load()
    assert set(table["config"]) == {good.key}
    assert sorted(table["run"]) == [0, 1, 2, 3]
    pd.testing.assert_frame_equal(result.episodes, table.reset_index(drop=True))

    # Running again retries only the failed tasks.
    backend = CountingBackend()
    again = run_grid([bad, good], 4, 3, EpisodeStore(store.path), backend, chunk=2)
    assert [t.config for t in backend.tasks] == [bad, bad]
    assert len(again.failures) == 2 and again.computed_runs == 0 and again.reused_runs == 4


def test_run_task_safely_turns_an_exception_into_a_report(tmp_path):
    bad = RunConfig(tactical="marl", model=str(tmp_path / "missing.pt"))
    result = run_task_safely(Task(bad, 5, 1, 9))
    assert result.episodes is None and "model file not found" in result.error
    assert result.task.name == "MARL, high demand, runs 5-5 (root seed 9)"

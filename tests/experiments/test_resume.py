"""A killed study resumes: torn last line repaired, finished runs reused, the same table."""

from __future__ import annotations

import pandas as pd
import pytest

from deconflict.errors import InputError
from deconflict.experiments.runner import EpisodeStore, SerialBackend, plan_tasks, run_grid
from tests.experiments.helpers import CONFIGS, CountingBackend, grid, stored

GRID = CONFIGS[1:3]  # rule-based, DCB C=2: a tactical and a strategic method


def torn_row(path) -> bytes:
    """Half of the file's last row, as a kill in the middle of a write leaves it."""
    last = path.read_bytes().rstrip(b"\n").rsplit(b"\n", 1)[-1]
    return last[: len(last) // 2]


def test_resume_after_a_kill_gives_the_uninterrupted_table(tmp_path):
    full = tmp_path / "a.csv"
    grid(full, SerialBackend(), GRID, runs=4, chunk=2)

    # The interrupted study: runs 0-2 of each configuration finished (run 2 alone, as the
    # part of chunk 2-3 that was done), then a kill in the middle of writing a row.
    killed = tmp_path / "b.csv"
    first = grid(killed, SerialBackend(), GRID, runs=3, chunk=2)
    assert first.computed_runs == 6 and first.reused_runs == 0
    with killed.open("ab") as fh:
        fh.write(torn_row(killed))
    assert not killed.read_bytes().endswith(b"\n")

    backend = CountingBackend()
    resumed = run_grid(list(GRID), 4, 0, EpisodeStore(killed), backend, chunk=2)
    assert not resumed.failures
    assert resumed.computed_runs == 2 and resumed.reused_runs == 6
    assert [(t.config, t.first_run, t.runs) for t in backend.tasks] == [
        (GRID[0], 3, 1),
        (GRID[1], 3, 1),
    ]
    pd.testing.assert_frame_equal(stored(killed, GRID), stored(full, GRID))
    pd.testing.assert_frame_equal(resumed.episodes, stored(full, GRID))
    # Every row in the file is whole: no torn row survived, none was written twice.
    raw = pd.read_csv(killed)
    assert len(raw) == 8 and not raw.duplicated(["config", "run"]).any()

    again = CountingBackend()
    rerun = run_grid(list(GRID), 4, 0, EpisodeStore(killed), again, chunk=2)
    assert again.tasks == [] and rerun.computed_runs == 0 and rerun.reused_runs == 8


def test_store_cuts_a_torn_last_line(tmp_path):
    path = tmp_path / "episodes.csv"
    grid(path, SerialBackend(), CONFIGS[:1], runs=2)
    whole = path.read_bytes()
    rows = EpisodeStore(path).load()
    with path.open("ab") as fh:
        fh.write(torn_row(path))
    store = EpisodeStore(path)
    assert path.read_bytes() == whole
    pd.testing.assert_frame_equal(store.load(), rows)
    assert store.done(0) == {(CONFIGS[0].key, 0), (CONFIGS[0].key, 1)}
    # New rows go on a line of their own.
    store.append(rows.iloc[:1])
    assert len(store.load()) == 3


def test_store_with_a_torn_header_starts_over(tmp_path):
    path = tmp_path / "episodes.csv"
    path.write_bytes(b"config,method,lev")
    store = EpisodeStore(path)
    assert path.read_bytes() == b"" and store.load().empty and store.done(0) == set()
    result = run_grid(list(CONFIGS[:1]), 2, 0, store, SerialBackend(), chunk=2)
    assert result.computed_runs == 2 and len(pd.read_csv(path)) == 2


def test_store_ignores_rows_of_another_seed(tmp_path):
    path = tmp_path / "episodes.csv"
    grid(path, SerialBackend(), CONFIGS[:1], runs=2, seed=0)
    store = EpisodeStore(path)
    assert store.done(1) == set()
    backend = CountingBackend()
    result = run_grid(list(CONFIGS[:1]), 2, 1, store, backend, chunk=2)
    assert result.computed_runs == 2 and len(backend.tasks) == 1
    assert set(result.episodes["root_seed"]) == {1}
    assert len(store.load()) == 4


def test_store_refuses_a_foreign_table(tmp_path):
    path = tmp_path / "episodes.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="no column 'config'"):
        EpisodeStore(path).done(0)


def test_plan_tasks_redoes_only_the_missing_stretches():
    key = CONFIGS[0].key
    done = {(key, 0), (key, 2), (key, 5), (key, 6), (key, 7)}
    tasks = plan_tasks(CONFIGS[:1], runs=8, seed=0, chunk=4, done=done)
    assert [(t.first_run, t.runs) for t in tasks] == [(1, 1), (3, 1), (4, 1)]


@pytest.mark.parametrize(
    "runs, chunk, message", [(0, 2, "--runs must be >= 1"), (2, 0, "--chunk must be >= 1")]
)
def test_plan_tasks_rejects_bad_sizes(runs, chunk, message):
    with pytest.raises(InputError, match=message):
        plan_tasks(CONFIGS[:1], runs=runs, seed=0, chunk=chunk)


def test_marl_rows_of_another_policy_file_are_not_resumed(tmp_path):
    import shutil

    from deconflict.experiments.config import RunConfig
    from deconflict.experiments.studies import StudyContext
    from deconflict.rl.inference import shipped_model_path

    model = tmp_path / "policy.pt"
    shutil.copy(shipped_model_path("marl-c10"), model)
    config = RunConfig(tactical="marl", model=str(model), flights_per_route=3)
    store = EpisodeStore(tmp_path / "episodes.csv")
    ctx = StudyContext(store, SerialBackend())
    first = ctx.episodes([config], 1, "marl")
    assert len(first) == 1 and store.models_path.exists()
    ctx.episodes([config], 1, "marl")  # same file: resumed
    assert ctx.computed_runs == 1 and ctx.reused_runs == 1

    shutil.copy(shipped_model_path("marl-c7"), model)  # retrained under the same path
    with pytest.raises(InputError, match="another policy file") as err:
        ctx.episodes([config], 1, "marl")
    assert str(store.path) in str(err.value)
    # Rows from before the record existed cannot be vouched for either.
    store.models_path.unlink()
    with pytest.raises(InputError, match="an unrecorded file"):
        ctx.episodes([config], 1, "marl")
    # Studies without MARL do not care.
    ctx.episodes([GRID[0]], 1, "rule")

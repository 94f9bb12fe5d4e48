"""Small grids and a backend that records what it was asked to run, for the runner tests."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path

import pandas as pd

from deconflict.experiments.config import RunConfig
from deconflict.experiments.runner import (
    Backend,
    EpisodeStore,
    GridResult,
    SerialBackend,
    Task,
    TaskResult,
    run_grid,
    select,
)

CONFIGS = (
    RunConfig(),
    RunConfig(tactical="rule"),
    RunConfig(strategic="milp", capacity=2),
    RunConfig(strategic="milp", capacity=4, tactical="rule"),
)
"""Cheap configurations: no intervention, rule-based, DCB, rule+DCB (all high demand)."""


class CountingBackend:
    """Wraps a backend and keeps every task it was given."""

    def __init__(self, inner: Backend | None = None) -> None:
        self.inner = inner or SerialBackend()
        self.workers = self.inner.workers
        self.tasks: list[Task] = []

    def run(self, tasks: Sequence[Task]) -> Iterator[TaskResult]:
        self.tasks.extend(tasks)
        yield from self.inner.run(tasks)

    def close(self) -> None:
        self.inner.close()


def grid(
    path: Path,
    backend: Backend,
    configs: Sequence[RunConfig] = CONFIGS,
    runs: int = 4,
    seed: int = 0,
    chunk: int = 2,
) -> GridResult:
    """Run a grid into ``path`` (an episodes.csv) and check that nothing failed."""
    result = run_grid(list(configs), runs, seed, EpisodeStore(path), backend, chunk)
    assert not result.failures, [f.error for f in result.failures]
    return result


def stored(
    path: Path, configs: Sequence[RunConfig] = CONFIGS, runs: int = 4, seed: int = 0
) -> pd.DataFrame:
    """The grid's rows as read back from the store, in the canonical order."""
    return select(EpisodeStore(path).load(), list(configs), runs, seed)

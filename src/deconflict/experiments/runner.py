"""Parallel Monte Carlo over a grid of configurations × runs, resumable, on any backend.

The grid is cut into tasks: a task is one configuration and a fixed block
(chunk) of consecutive runs, simulated together as one batch. Run k of every
configuration uses child k of the root seed (common random numbers: run k of
"rule" and of "MARL" fly the same demand), the same seed ``deconflict
simulate --seed S`` gives its episode k. Since the chunks depend only on the
chunk size, never on the workers or the backend, the tables are identical
whatever runs them.

Every finished task appends its rows (one per episode) to ``episodes.csv`` as
one record of an :class:`~deconflict.folders.AppendJournal`. Running the same
grid again against the same file skips the runs already there, so a killed
study resumes where it stopped and loses at most the tasks that were in flight.
"""

from __future__ import annotations

import socket
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any, Protocol

import pandas as pd

from deconflict.errors import InputError
from deconflict.experiments.config import RunConfig
from deconflict.experiments.montecarlo import run_monte_carlo
from deconflict.experiments.store import EpisodeStore
from deconflict.threads import THREAD_VARS, limit_threads


@dataclass(frozen=True)
class Task:
    """One configuration's runs ``first_run .. first_run + runs - 1``, simulated as one batch."""

    config: RunConfig
    first_run: int
    runs: int
    seed: int

    @property
    def name(self) -> str:
        """E.g. ``rule+DCB C=4, high demand, runs 10-19 (root seed 0)``."""
        last = self.first_run + self.runs - 1
        return (
            f"{self.config.label}, {self.config.level} demand, "
            f"runs {self.first_run}-{last} (root seed {self.seed})"
        )


@dataclass
class TaskResult:
    """What came back from a task: its episode rows, or the error that stopped it."""

    task: Task
    episodes: pd.DataFrame | None
    error: str | None
    wall_s: float


def simulate_task(task: Task) -> pd.DataFrame:
    """Simulate a task; one row per episode, the configuration's fields first."""
    spec = task.config.spec(task.runs, task.seed, first_run=task.first_run)
    result = run_monte_carlo(spec, keep_tables=False)
    table = result.episodes.rename(columns={"episode": "run"})
    cols = task.config.columns()
    for k, (name, value) in enumerate(cols.items()):
        table.insert(k, name, [value] * len(table))
    table.insert(len(cols), "root_seed", task.seed)
    return table


def run_task_safely(task: Task) -> TaskResult:
    """Run a task in a worker; an exception becomes an error report instead of a crash."""
    limit_threads(torch_too=True)
    t0 = time.perf_counter()
    try:
        table = simulate_task(task)
    except Exception as exc:  # noqa: BLE001 - reported with the task, the others go on
        detail = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        return TaskResult(
            task, None, f"{detail}\n{traceback.format_exc()}", time.perf_counter() - t0
        )
    return TaskResult(task, table, None, time.perf_counter() - t0)


# --------------------------------------------------------------------------- backends


class Backend(Protocol):
    """Runs tasks and yields their results in the order they finish."""

    workers: int

    def run(self, tasks: Sequence[Task]) -> Iterator[TaskResult]:
        """Results of ``tasks`` as they finish."""
        ...

    def close(self) -> None:
        """Release workers."""
        ...


class SerialBackend:
    """Tasks one after another in this process (``--workers 1``)."""

    workers = 1

    def run(self, tasks: Sequence[Task]) -> Iterator[TaskResult]:
        for task in tasks:
            yield run_task_safely(task)

    def close(self) -> None:
        pass


def _init_worker() -> None:
    limit_threads(torch_too=True)


class ProcessBackend:
    """A local pool of worker processes (spawned, so they share no state with this one)."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise InputError(f"--workers must be >= 1 (got {workers})")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def run(self, tasks: Sequence[Task]) -> Iterator[TaskResult]:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                self.workers, mp_context=get_context("spawn"), initializer=_init_worker
            )
        pending: dict[Future[TaskResult], Task] = {
            self._pool.submit(run_task_safely, t): t for t in tasks
        }
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                task = pending.pop(future)
                try:
                    yield future.result()
                except Exception as exc:  # noqa: BLE001 - a worker died (killed, segfault)
                    yield TaskResult(task, None, f"worker process failed: {exc!r}", 0.0)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None


def check_ray_address(address: str, timeout_s: float = 3.0) -> None:
    """Fail fast, with a clear error, when a ``host:port`` Ray address does not answer.

    ``auto`` (find a running cluster) and ``local`` are left to Ray itself.
    """
    if address in ("auto", "local"):
        return
    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise InputError(f"Ray address '{address}' is not host:port, 'auto' or 'local'")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        raise InputError(
            f"cannot reach a Ray cluster at '{address}' ({exc.strerror or exc}): start one with "
            "`ray start --head`, give its address, or leave --address out to start a local one"
        ) from exc


class RayBackend:
    """Tasks as Ray remote calls, on an existing cluster (``address``) or a local one."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        try:
            import ray
        except ImportError as exc:
            raise InputError(
                "the Ray backend needs Ray: pip install 'deconflict[ray]' (or use --backend local)"
            ) from exc
        if workers < 1:
            raise InputError(f"--workers must be >= 1 (got {workers})")
        self.workers = workers
        self._ray = ray
        self._started = False
        if address is not None:
            check_ray_address(address)
        if not ray.is_initialized():
            env = {"env_vars": {var: "1" for var in THREAD_VARS}}
            kwargs: dict[str, Any] = {"log_to_driver": False, "runtime_env": env}
            if address is None:
                kwargs.update(num_cpus=workers, include_dashboard=False)
            try:
                ray.init(address=address, **kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                where = f"at '{address}'" if address else "on this machine"
                raise InputError(f"cannot start or join a Ray cluster {where}: {exc}") from exc
            self._started = True
        self._remote = ray.remote(num_cpus=1)(run_task_safely)

    def run(self, tasks: Sequence[Task]) -> Iterator[TaskResult]:
        ray = self._ray
        pending = {self._remote.remote(t): t for t in tasks}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                task = pending.pop(ref)
                try:
                    yield ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - the worker died (ray.exceptions.*)
                    yield TaskResult(task, None, f"Ray task failed: {exc}", 0.0)

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False


BACKENDS = ("local", "ray")
"""Backend names of ``--backend``."""


def make_backend(name: str, workers: int, address: str | None = None) -> Backend:
    """``local`` (a process pool; in-process for one worker) or ``ray``."""
    if name == "local":
        if address is not None:
            raise InputError("--address is for --backend ray")
        return SerialBackend() if workers == 1 else ProcessBackend(workers)
    if name == "ray":
        return RayBackend(workers, address)
    raise InputError(f"unknown backend '{name}': use one of {', '.join(BACKENDS)}")


# --------------------------------------------------------------------------- grid


def plan_tasks(
    configs: Iterable[RunConfig],
    runs: int,
    seed: int,
    chunk: int,
    done: set[tuple[str, int]] | None = None,
) -> list[Task]:
    """Tasks for the runs of every configuration not in ``done``, chunk by chunk.

    Chunk j covers runs ``j·chunk .. (j+1)·chunk − 1``; a partly done chunk
    becomes a task for its missing runs (each contiguous stretch).
    """
    if runs < 1:
        raise InputError(f"--runs must be >= 1 (got {runs})")
    if chunk < 1:
        raise InputError(f"--chunk must be >= 1 (got {chunk})")
    done = done or set()
    tasks = []
    for config in configs:
        key = config.key
        for start in range(0, runs, chunk):
            missing = [k for k in range(start, min(start + chunk, runs)) if (key, k) not in done]
            while missing:
                first = missing[0]
                n = 1
                while n < len(missing) and missing[n] == first + n:
                    n += 1
                tasks.append(Task(config, first, n, seed))
                missing = missing[n:]
    return tasks


@dataclass
class GridResult:
    """Episode rows of every configuration (sorted) and the tasks that failed."""

    episodes: pd.DataFrame
    failures: list[TaskResult]
    computed_runs: int
    reused_runs: int
    wall_s: float


def select(table: pd.DataFrame, configs: Sequence[RunConfig], runs: int, seed: int) -> pd.DataFrame:
    """Rows of ``configs`` with run < ``runs`` and root seed ``seed``, by configuration and run."""
    if table.empty:
        return table
    order = {c.key: i for i, c in enumerate(configs)}
    keep = table["config"].isin(order) & (table["run"] < runs) & (table["root_seed"] == seed)
    rows = table[keep].copy()
    rows["_order"] = rows["config"].map(order)
    rows = rows.sort_values(["_order", "run"], kind="stable").drop(columns="_order")
    return rows.drop_duplicates(["config", "run"]).reset_index(drop=True)


def run_grid(
    configs: Sequence[RunConfig],
    runs: int,
    seed: int,
    store: EpisodeStore,
    backend: Backend,
    chunk: int = 10,
    on_result: Callable[[TaskResult], None] | None = None,
) -> GridResult:
    """Simulate every configuration's runs that ``store`` does not hold yet, then read all back.

    ``on_result`` sees every finished task (progress bars); failed tasks are
    collected, and every other result is kept.
    """
    t0 = time.perf_counter()
    done = store.done(seed)
    tasks = plan_tasks(configs, runs, seed, chunk, done)
    wanted = len(configs) * runs
    todo = sum(t.runs for t in tasks)
    failures: list[TaskResult] = []
    for result in backend.run(tasks):
        if result.episodes is not None:
            store.append(result.episodes)
        else:
            failures.append(result)
        if on_result is not None:
            on_result(result)
    return GridResult(
        episodes=select(store.load(), configs, runs, seed),
        failures=failures,
        computed_runs=todo - sum(f.task.runs for f in failures),
        reused_runs=wanted - todo,
        wall_s=time.perf_counter() - t0,
    )


__all__ = [
    "BACKENDS",
    "Backend",
    "EpisodeStore",
    "GridResult",
    "ProcessBackend",
    "RayBackend",
    "SerialBackend",
    "Task",
    "TaskResult",
    "check_ray_address",
    "make_backend",
    "plan_tasks",
    "run_grid",
    "run_task_safely",
    "select",
    "simulate_task",
]

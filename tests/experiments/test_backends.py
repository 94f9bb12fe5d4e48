"""Whatever runs the tasks (in-process, a local process pool), the table is the same."""

from __future__ import annotations

import pandas as pd
import pytest

from deconflict.errors import InputError
from deconflict.experiments.config import RunConfig
from deconflict.experiments.runner import (
    EpisodeStore,
    ProcessBackend,
    SerialBackend,
    check_ray_address,
    make_backend,
    run_grid,
)
from tests.experiments.helpers import CONFIGS, grid, stored


def test_serial_and_process_pool_give_identical_tables(tmp_path):
    configs = CONFIGS[:3]
    serial = grid(tmp_path / "serial.csv", SerialBackend(), configs, runs=4, seed=3, chunk=2)
    # One pool start (they are slow) also checks that a crash in a worker is reported.
    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a model")
    bad = RunConfig(tactical="marl", model=str(broken))
    pool = ProcessBackend(2)
    try:
        parallel = run_grid([*configs, bad], 4, 3, EpisodeStore(tmp_path / "pool.csv"), pool, 2)
    finally:
        pool.close()
    assert sorted(f.task.name for f in parallel.failures) == [
        "MARL, high demand, runs 0-1 (root seed 3)",
        "MARL, high demand, runs 2-3 (root seed 3)",
    ]
    assert all("not a readable model file" in f.error for f in parallel.failures)
    assert serial.computed_runs == parallel.computed_runs == 4 * len(configs)
    a = stored(tmp_path / "serial.csv", configs, seed=3)
    b = stored(tmp_path / "pool.csv", configs, seed=3)
    assert len(a) == 4 * len(configs)
    pd.testing.assert_frame_equal(a, b)
    assert a.equals(b)


def test_make_backend_by_name():
    assert isinstance(make_backend("local", 1), SerialBackend)
    pool = make_backend("local", 2)
    assert isinstance(pool, ProcessBackend) and pool.workers == 2
    pool.close()


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: make_backend("spark", 2), "unknown backend 'spark'"),
        (lambda: make_backend("local", 2, "127.0.0.1:6379"), "--address is for --backend ray"),
        (lambda: ProcessBackend(0), "--workers must be >= 1"),
        (lambda: check_ray_address("nowhere"), "is not host:port"),
    ],
)
def test_backend_errors(call, message):
    with pytest.raises(InputError, match=message):
        call()


def test_unreachable_ray_address_fails_fast():
    import time

    t0 = time.perf_counter()
    with pytest.raises(InputError, match="cannot reach a Ray cluster at '127.0.0.1:1'"):
        check_ray_address("127.0.0.1:1", timeout_s=2.0)
    assert time.perf_counter() - t0 < 5
    check_ray_address("auto")  # left to Ray

"""The Ray backend (a local cluster started here) gives the serial backend's table."""

from __future__ import annotations

import pandas as pd
import pytest

from deconflict.errors import InputError
from deconflict.experiments.runner import RayBackend, SerialBackend
from tests.experiments.helpers import CONFIGS, grid, stored


@pytest.fixture(scope="module")
def ray_backend():
    try:
        backend = RayBackend(2)
    except InputError as exc:
        if "cannot start or join a Ray cluster" in str(exc):
            pytest.skip(f"ray.init cannot start a local Ray cluster on this machine: {exc}")
        raise
    yield backend
    backend.close()
    assert not backend._ray.is_initialized()


def test_ray_and_serial_give_identical_tables(tmp_path, ray_backend):
    configs = CONFIGS[:3]
    on_ray = grid(tmp_path / "ray.csv", ray_backend, configs, runs=4, seed=11, chunk=2)
    serial = grid(tmp_path / "serial.csv", SerialBackend(), configs, runs=4, seed=11, chunk=2)
    assert on_ray.computed_runs == serial.computed_runs == 12
    a = stored(tmp_path / "ray.csv", configs, 4, 11)
    b = stored(tmp_path / "serial.csv", configs, 4, 11)
    assert len(a) == 12
    pd.testing.assert_frame_equal(a, b)


def test_the_city_on_ray_gives_the_serial_table(tmp_path, ray_backend):
    """Issue 9's scale-out: city days (2,402 flights each, drawn from the OD model per run) with
    heuristic DCB, one task per run, on the local Ray cluster and serially."""
    from deconflict.experiments.config import RunConfig

    city = {"scenario": "dfw-city-v1", "generator": "od"}
    configs = [RunConfig(**city, strategic="heuristic", capacity=7)]
    on_ray = grid(tmp_path / "ray.csv", ray_backend, configs, runs=2, seed=5, chunk=1)
    serial = grid(tmp_path / "serial.csv", SerialBackend(), configs, runs=2, seed=5, chunk=1)
    assert on_ray.computed_runs == serial.computed_runs == 2
    a = stored(tmp_path / "ray.csv", configs, 2, 5)
    b = stored(tmp_path / "serial.csv", configs, 2, 5)
    assert len(a) == 2 and (a["flights"] > 2000).all()
    pd.testing.assert_frame_equal(a, b)

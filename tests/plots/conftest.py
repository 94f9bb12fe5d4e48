"""Small recorded runs made with the real CLI, shared by the replay and speed-curve tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.plots.plots_helpers import invoke


@pytest.fixture(scope="session")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Two rule-based runs (paper preset and default) with trajectories, one without."""
    root = tmp_path_factory.mktemp("runs")
    common = ["simulate", "--level", "high", "--runs", "2", "--flights-per-route", "4", "--json"]
    runs = {"paper": root / "paper", "default": root / "default", "bare": root / "bare"}
    invoke(
        *common,
        "--tactical",
        "rule",
        "--rule-preset",
        "paper",
        "--trajectories",
        "--out",
        str(runs["paper"]),
    )
    invoke(*common, "--tactical", "rule", "--trajectories", "--out", str(runs["default"]))
    invoke(*common, "--tactical", "rule", "--out", str(runs["bare"]))
    return runs

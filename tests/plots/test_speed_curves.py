"""Speed curves (the paper's Figure 8) from recorded runs, through the real CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from deconflict.errors import InputError
from deconflict.plots.recorded import load_recorded_episode
from deconflict.plots.speed import choose_flights, plot_speed_curves, speed_curves, spread_indices
from deconflict.units import KT_TO_MPS
from tests.cli_helpers import run_cli
from tests.plots.plots_helpers import invoke


def test_spread_indices_pick_uniformly() -> None:
    assert spread_indices(30, 8) == [0, 4, 8, 12, 17, 21, 25, 29]
    assert spread_indices(5, 8) == [0, 1, 2, 3, 4]
    with pytest.raises(InputError):
        spread_indices(30, 0)


def test_curves_are_the_recorded_speeds_in_knots(recorded: dict[str, Path]) -> None:
    record = load_recorded_episode(recorded["paper"], 0)
    ids = choose_flights(record, 3)
    curves = speed_curves(record, ids)
    slots = [record.flight_ids.index(f) for f in ids]
    np.testing.assert_allclose(curves.speed_kt, record.speed_mps[:, slots] / KT_TO_MPS)
    speeds = curves.speed_kt[~np.isnan(curves.speed_kt)]
    assert speeds.min() >= 10.0 - 1e-3 and speeds.max() <= 70.0 + 1e-3
    ax = plot_speed_curves(curves, Figure().add_subplot())
    assert [line.get_label() for line in ax.get_lines()] == ids
    assert choose_flights(record, 8, [ids[1]]) == [ids[1]]
    with pytest.raises(InputError, match="not in episode"):
        choose_flights(record, 8, ["Z999"])


def test_cli_draws_one_panel_per_run(recorded: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "speed.png"
    text = invoke(
        "plot",
        "speed-curves",
        str(recorded["paper"]),
        str(recorded["default"]),
        "--aircraft",
        "8",
        "--out",
        str(out),
    )
    assert "8 aircraft, 2 runs" in text
    with Image.open(out) as image:
        assert image.size[1] > 500  # two stacked panels
    ids = load_recorded_episode(recorded["paper"], 1).flight_ids[:2]
    invoke(
        "plot",
        "speed-curves",
        str(recorded["paper"]),
        "--episode",
        "1",
        "--flights",
        ",".join(ids),
        "--out",
        str(tmp_path / "two.png"),
    )
    assert (tmp_path / "two.png").is_file()


def test_cli_speed_curves_bad_input_exit_2(
    recorded: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "s.png")
    res = run_cli(["plot", "speed-curves", str(recorded["bare"]), "--out", out], capsys)
    assert res.code == 2 and "--trajectories" in res.err
    res = run_cli(
        ["plot", "speed-curves", str(recorded["paper"]), "--flights", "Q1", "--out", out], capsys
    )
    assert res.code == 2 and "not in episode" in " ".join(res.err.split())
    res = run_cli(
        ["plot", "speed-curves", str(recorded["paper"]), "--out", str(tmp_path / "s.xyz")], capsys
    )
    assert res.code == 2 and "cannot write" in res.err

"""``deconflict simulate --tactical rule`` through the console script: results and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.cli_helpers import run_cli


@pytest.mark.parametrize("detection", ["forward", "all"])
def test_rule_runs_and_gives_alerts(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, detection: str
) -> None:
    res = run_cli(
        [
            "simulate",
            "--level",
            "high",
            "--runs",
            "2",
            "--tactical",
            "rule",
            "--rule-preset",
            "paper",
            "--detection",
            detection,
            "--json",
            "--out",
            str(tmp_path / "run"),
        ],
        capsys,
    )
    summary = json.loads(res.out)
    assert res.code == 0 and summary["alerts_per_flight"] > 1.0
    assert summary["unfinished_flights"] == 0
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["tactical"]["method"] == "rule" and config["tactical"]["detection"] == detection


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tactical", "rules"], "unknown tactical method 'rules'"),
        (["--tactical", "rule", "--rule-preset", "gentle"], "unknown rule preset 'gentle'"),
        (["--tactical", "rule", "--d-ls", "1200", "--d-hs", "800"], "smaller than d_hs"),
        (["--tactical", "rule", "--d-ls", "1300"], "smaller than d_hs"),
        (["--tactical", "rule", "--obs-range", "-10"], "--obs-range must be in (0, "),
        (["--tactical", "rule", "--obs-range", "900"], "exceeds the observation range"),
        (["--tactical", "rule", "--detection", "behind"], "unknown detection mode"),
    ],
)
def test_bad_tactical_input_exits_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, args: list[str], message: str
) -> None:
    res = run_cli(["simulate", "--runs", "1", "--out", str(tmp_path / "r"), *args], capsys)
    assert res.code == 2
    assert message in " ".join(res.err.split())

"""``study.toml`` and ``train.toml``: every study and training folder holds the file that
``deconflict run`` replays into the same tables."""

from __future__ import annotations

import shlex
import tomllib

import pytest

from tests.cli_helpers import run_cli

PMAC = shlex.split("experiment pmac --runs 2 --workers 1")


def test_a_study_folder_replays_into_the_same_tables(tmp_path, capsys):
    first, again = tmp_path / "first", tmp_path / "again"
    res = run_cli([*PMAC, "--scenario", "icm-paper-v1", "--out", str(first)], capsys)
    assert res.code == 0, res.err + res.out
    recorded = tomllib.loads((first / "study.toml").read_text(encoding="utf-8"))
    assert recorded["command"] == "experiment pmac"
    options = recorded["options"]
    assert options["runs"] == 2 and options["scenario"] == "icm-paper-v1"
    assert options["speed-factor-sd"] == 0.0 and "departure-error" not in options  # None
    assert not {"out", "overwrite", "workers", "backend"} & set(options)

    replayed = run_cli(["run", str(first / "study.toml"), "--out", str(again)], capsys)
    assert replayed.code == 0, replayed.err + replayed.out
    for name in ("pmac.json", "episodes.csv", "pmac.config.json", "study.toml"):
        assert (again / name).read_bytes() == (first / name).read_bytes(), name
    # without --out: the folder holding the file, whose episodes are all kept
    before = (first / "episodes.csv").read_bytes()
    assert run_cli(["run", str(first / "study.toml")], capsys).code == 0
    assert (first / "episodes.csv").read_bytes() == before


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize(
    "text, message",
    [
        ('command = "experiment capacity-sweep"\n[options]\nrunz = 3\n', "unknown key 'runz'"),
        ('command = "experiment comparison"\n[options]\nout = "x"\n', "[options] out: give it"),
        ('command = "simulate"\n', "command 'simulate' cannot be replayed"),
        ('command = "reproduce"\nextra = 1\n', "unknown key 'extra'"),
        ('command = "train"\n[options]\nreward = 3\n', None),  # a value: the command decides
        ('command = "train"\n[options]\nanneal-lr = "yes"\n', "anneal-lr must be true or false"),
        ('command = "train"\n[options]\nseed = [1, 2]\n', "seed takes one value, not a list"),
    ],
)
def test_a_bad_replay_file_is_refused_by_name(tmp_path, capsys, text, message):
    res = run_cli(["run", _write(tmp_path / "study.toml", text)], capsys)
    assert res.code == 2
    if message is not None:
        assert message in " ".join(res.err.split())
        assert "study.toml" in res.err


def test_a_replayed_value_goes_through_the_command_s_own_checks(tmp_path, capsys):
    text = 'command = "experiment capacity-sweep"\n[options]\nruns = 0\n'
    res = run_cli(["run", _write(tmp_path / "study.toml", text), "--out", str(tmp_path)], capsys)
    assert res.code == 2 and "--runs" in res.err  # the range check of --runs itself
    assert not (tmp_path / "episodes.csv").exists()


TINY_TRAIN = shlex.split(
    "train --capacity none --episodes 2 --episodes-per-update 2 --pool-size 2 --eval-every 1 "
    "--eval-episodes 1 --heldout-episodes 0 --no-pipeline --reward delay_penalty=0.1"
)


def test_a_training_run_replays_into_the_same_log_and_model(tmp_path, capsys):
    first, again = tmp_path / "first", tmp_path / "again"
    res = run_cli([*TINY_TRAIN, "--out", str(first)], capsys)
    assert res.code == 0, res.err + res.out
    options = tomllib.loads((first / "train.toml").read_text(encoding="utf-8"))["options"]
    assert options["reward"] == ["delay_penalty=0.1"] and options["pipeline"] is False

    replayed = run_cli(["run", str(first / "train.toml"), "--out", str(again)], capsys)
    assert replayed.code == 0, replayed.err + replayed.out
    for name in ("config.json", "log.csv"):
        assert (again / name).read_bytes() == (first / name).read_bytes(), name

    # A resume to a new total is recorded, so the file still describes the run.
    more = run_cli(["train", "--resume", str(first), "--episodes", "4"], capsys)
    assert more.code == 0, more.err + more.out
    options = tomllib.loads((first / "train.toml").read_text(encoding="utf-8"))["options"]
    assert options["episodes"] == 4

"""The simulate command end to end: run directory, JSON, determinism, custom files."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest

from tests.cli_helpers import run_cli

KEYS = [
    "flights",
    "flight_hours",
    "lowc_per_fh",
    "nmac_per_fh",
    "mac_est_per_100k_fh",
    "lowc_encounters_per_fh",
    "nmac_encounters_per_fh",
    "mac_events",
    "ground_delay_s",
    "airborne_delay_s",
    "alerts_per_flight",
]


def simulate(tmp_path: Path, capsys, name: str, *extra: str) -> tuple[dict, Path]:
    out = tmp_path / name
    res = run_cli(
        ["simulate", "--runs", "12", "--seed", "7", "--json", "--out", str(out), *extra], capsys
    )
    assert res.code == 0, res.err
    return json.loads(res.out), out


def test_json_has_every_metric_with_ci(tmp_path, capsys):
    summary, out = simulate(tmp_path, capsys, "a")
    for key in KEYS:
        assert key in summary and f"{key}_ci95" in summary
    assert summary["flights"] == 30
    assert summary["lowc_per_fh"] > 0 and summary["ground_delay_s"] > 0
    assert summary["airborne_delay_s"] == 0 and summary["alerts_per_flight"] == 0
    for name in (
        "config.json",
        "manifest.json",
        "flights.csv",
        "episodes.csv",
        "events.csv",
        "summary.json",
    ):
        assert (out / name).exists(), name
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seed"] == 7 and manifest["version"]
    assert len(pd.read_csv(out / "episodes.csv")) == 12
    assert len(pd.read_csv(out / "flights.csv")) == 12 * 30


def test_same_seed_same_tables_whatever_the_batch_size(tmp_path, capsys):
    s1, a = simulate(tmp_path, capsys, "a")
    s2, b = simulate(tmp_path, capsys, "b", "--batch-size", "5")
    for name in ("flights.csv", "episodes.csv", "events.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(a / name), pd.read_csv(b / name))
    assert {k: s1[k] for k in KEYS} == {k: s2[k] for k in KEYS}
    s3, _ = simulate(tmp_path, capsys, "c", "--seed", "8")
    assert s3["lowc_per_fh"] != s1["lowc_per_fh"]


def test_custom_network_and_demand_file(tmp_path, capsys):
    net = tmp_path / "my_network.toml"
    assert run_cli(["scenario", "export", "icm-paper-v1", "--out", str(net)], capsys).code == 0
    demand = tmp_path / "demand.csv"
    assert (
        run_cli(
            [
                "demand",
                "--scenario",
                str(net),
                "--level",
                "medium",
                "--seed",
                "3",
                "--out",
                str(demand),
            ],
            capsys,
        ).code
        == 0
    )
    res = run_cli(
        [
            "simulate",
            "--scenario",
            str(net),
            "--demand",
            str(demand),
            "--runs",
            "1",
            "--json",
            "--out",
            str(tmp_path / "r"),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    summary = json.loads(res.out)
    assert summary["flights"] == 30
    assert summary["runs"] == 1 and summary["lowc_per_fh_ci95"] is None


def test_table_output(tmp_path, capsys):
    res = run_cli(
        ["simulate", "--runs", "3", "--level", "low", "--out", str(tmp_path / "t")], capsys
    )
    assert res.code == 0
    assert "est. MAC / 100k fh" in res.out and "run directory" in res.out


@pytest.mark.parametrize(
    "args, message",
    [
        (["--runs", "0"], "runs must be >= 1"),
        (["--level", "extreme"], "unknown demand level"),
        (["--tactical", "psychic"], "unknown tactical method"),
        (["--strategic", "oracle"], "unknown strategic method"),
        (["--dt", "2", "--decision-interval", "5"], "must be a positive multiple"),
    ],
)
def test_bad_options_exit_2(tmp_path, capsys, args, message):
    res = run_cli(["simulate", *args, "--out", str(tmp_path / "x")], capsys)
    assert res.code == 2
    assert message in res.err


def test_json_carries_the_basis_and_the_verdict(tmp_path, capsys):
    summary, out = simulate(tmp_path, capsys, "v")
    assert summary["basis"] == "default"
    assert summary["tls_verdict"] in ("meets", "fails", "undecided")
    assert summary["p_mac_basis"] == "encounter" == summary["nmac_count_basis"]
    assert summary["mac_est_upper95_per_100k_fh"] >= summary["mac_est_pooled_per_100k_fh"]
    # unmitigated traffic: collisions end both flights, and the estimate fails the TLS
    assert summary["collided_flights"] > 0 and summary["tls_verdict"] == "fails"
    config = json.loads((out / "config.json").read_text())
    assert config["sim"]["on_mac"] == "remove-both"
    assert config["metrics"]["basis"] == "default"
    assert "encounter" in config["metrics"]["p_mac_given_nmac"]
    paper, out = simulate(tmp_path, capsys, "p", "--basis", "paper")
    assert paper["p_mac_given_nmac"] == 5.038e-3 and paper["p_mac_basis"] == "sample_1s"
    assert paper["nmac_count_basis"] == "sample_decision"
    assert json.loads((out / "config.json").read_text())["sim"]["on_mac"] == "remove-follower"
    episodes = pd.read_csv(out / "episodes.csv")
    assert (episodes["paper_flight_hours"] < episodes["flight_hours"]).all()


def test_runs_auto_stops_on_a_decided_verdict(tmp_path, capsys):
    summary, _ = simulate(
        tmp_path, capsys, "auto", "--runs", "auto", "--max-runs", "40", "--auto-step", "10"
    )
    assert summary["tls_verdict"] == "fails" and summary["runs"] == 10
    assert summary["runs_auto"]["max_looks"] == 4


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--runs", "auto"], "needs a cap"),
        (["--runs", "auto", "--max-runs", "5"], "below one batch"),
        (["--runs", "many"], "'many'"),
        (["--on-mac", "bounce"], "unknown on-MAC mode"),
        (["--basis", "sampled"], "unknown basis"),
        (["--p-mac", "2"], r"\(0, 1\]"),
        (["--p-mac", "paper"], "'sample_1s' basis"),
    ],
)
def test_bad_basis_options_are_clear_errors(tmp_path, capsys, args, message):
    res = run_cli(["simulate", "--runs", "2", "--out", str(tmp_path / "x"), *args], capsys)
    assert res.code == 2
    assert re.search(message, res.err + res.out)


def test_many_demand_files_one_run_each_in_one_call(tmp_path, capsys):
    for k in range(3):
        res = run_cli(["demand", "--seed", str(k), "--out", str(tmp_path / f"d{k}.csv")], capsys)
        assert res.code == 0, res.err
    many = tmp_path / "many"
    res = run_cli(
        ["simulate", "--demand", str(tmp_path / "d*.csv"), "--json", "--out", str(many)], capsys
    )
    assert res.code == 0, res.err
    assert json.loads(res.out)["runs"] == 3
    episodes = pd.read_csv(many / "episodes.csv")
    assert list(episodes["demand_source"]) == [str(tmp_path / f"d{k}.csv") for k in range(3)]
    config = json.loads((many / "config.json").read_text())
    assert len(config["demand"]["files"]) == 3
    # run 0 of the batch is the same episode as the first file flown alone (same child seed)
    one = tmp_path / "one"
    res = run_cli(
        [
            "simulate",
            "--demand",
            str(tmp_path / "d0.csv"),
            "--runs",
            "1",
            "--json",
            "--out",
            str(one),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    alone = pd.read_csv(one / "flights.csv")
    batch = pd.read_csv(many / "flights.csv")
    first = batch[batch["episode"] == 0].reset_index(drop=True)
    pd.testing.assert_frame_equal(first, alone)
    # several files fix the number of runs; a pattern that matches nothing is named
    res = run_cli(["simulate", "--demand", str(tmp_path / "d*.csv"), "--runs", "5"], capsys)
    assert res.code == 2 and "3 demand files" in res.err
    res = run_cli(["simulate", "--demand", str(tmp_path / "x*.csv")], capsys)
    assert res.code == 2 and "no file matches" in res.err

"""``deconflict experiment`` and ``deconflict reproduce`` through the real entry point."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pandas as pd
import pytest

from tests.cli_helpers import run_cli


def flat(text: str) -> str:
    """Output with rich's line wrapping undone."""
    return " ".join(text.split())


def lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


SWEEP = [
    "experiment",
    "capacity-sweep",
    "--capacities",
    "1,2",
    "--tactical",
    "none,rule",
    "--runs",
    "2",
    "--workers",
    "1",
]


def test_capacity_sweep_end_to_end_and_rerun_computes_nothing(tmp_path, capsys):
    out = tmp_path / "sweep"
    res = run_cli([*SWEEP, "--out", str(out)], capsys)
    assert res.code == 0, res.err + res.out
    for name in (
        "capacity_sweep.csv",
        "tls.csv",
        "capacity_sweep.png",
        "episodes.csv",
        "p_mac.json",
        "capacity-sweep.config.json",
        "manifest.json",
    ):
        assert (out / name).is_file(), name
    assert not (out / "failures.json").exists()
    episodes = pd.read_csv(out / "episodes.csv")
    assert len(episodes) == 2 * 2 * 2
    assert sorted(set(episodes["method"])) == ["DCB C=1", "DCB C=2", "rule+DCB C=1", "rule+DCB C=2"]
    table = pd.read_csv(out / "capacity_sweep.csv")
    assert len(table) == 4 and set(table["runs"]) == {2}
    assert set(pd.read_csv(out / "tls.csv")["tactical"]) == {"none", "rule"}
    assert "largest C meeting the TLS" in flat(res.out)

    before = (out / "episodes.csv").read_bytes()
    sweep = (out / "capacity_sweep.csv").read_bytes()
    again = run_cli([*SWEEP, "--out", str(out)], capsys)
    assert again.code == 0, again.err + again.out
    assert (out / "episodes.csv").read_bytes() == before
    assert (out / "capacity_sweep.csv").read_bytes() == sweep
    # The folder's study.toml replays the same command: everything is reused, nothing changes.
    replayed = run_cli(["run", str(out / "study.toml")], capsys)
    assert replayed.code == 0, replayed.err + replayed.out
    assert (out / "episodes.csv").read_bytes() == before
    assert (out / "capacity_sweep.csv").read_bytes() == sweep

    # Other options are another study: refused, naming the difference, and nothing touched;
    # --overwrite replaces it. --workers and --chunk are not options of the study.
    more = [*SWEEP[:-4], "--runs", "3", "--workers", "1", "--out", str(out)]
    refused = run_cli(more, capsys)
    assert refused.code == 2 and '`"runs": 2,`, this run `"runs": 3,`' in flat(refused.err)
    assert (out / "episodes.csv").read_bytes() == before
    same = run_cli([*SWEEP[:-2], "--workers", "2", "--chunk", "1", "--out", str(out)], capsys)
    assert same.code == 0, same.err + same.out
    assert (out / "capacity_sweep.csv").read_bytes() == sweep
    replaced = run_cli([*more, "--overwrite"], capsys)
    assert replaced.code == 0, replaced.err + replaced.out
    assert lines(out / "episodes.csv") == 1 + 2 * 2 * 3


NOISE = ["--departure-error", "normal:15", "--speed-factor-sd", "0.03"]
DCB7 = [*SWEEP[:2], "--capacities", "7", "--tactical", "none", *SWEEP[6:]]


def test_sweep_under_uncertainty_is_recorded_reproducible_and_never_mixed(tmp_path, capsys):
    out = tmp_path / "sweep"
    plain = run_cli([*DCB7, "--out", str(out)], capsys)
    assert plain.code == 0, plain.err + plain.out
    plain_rows = pd.read_csv(out / "episodes.csv")
    plain_table = pd.read_csv(out / "capacity_sweep.csv")
    assert list(plain_table["uncertainty"]) == ["none"]

    # Same folder under uncertainty: another study, refused by name, nothing touched.
    before = (out / "episodes.csv").read_bytes()
    refused = run_cli([*DCB7, *NOISE, "--out", str(out)], capsys)
    assert refused.code == 2 and '`"departure": "none",`' in flat(refused.err)
    assert (out / "episodes.csv").read_bytes() == before

    noisy_out = tmp_path / "noisy"
    noisy = run_cli([*DCB7, *NOISE, "--out", str(noisy_out)], capsys)
    assert noisy.code == 0, noisy.err + noisy.out
    assert "flown under ETA uncertainty: departures normal(0, 15 s), speed ±3%" in flat(noisy.out)
    noisy_rows = pd.read_csv(noisy_out / "episodes.csv")
    assert len(noisy_rows) == 2
    assert set(noisy_rows["config"]).isdisjoint(plain_rows["config"])  # keys name the noise
    assert (noisy_rows["flight_hours"] != plain_rows["flight_hours"]).all()
    table = pd.read_csv(noisy_out / "capacity_sweep.csv")
    assert list(table["uncertainty"]) == ["departures normal(0, 15 s), speed ±3%"]
    numbers = ["lowc_per_fh", "ground_delay_s", "mac_est_per_100k_fh"]
    assert not table[numbers].equals(plain_table[numbers])
    config = json.loads((noisy_out / "capacity-sweep.config.json").read_text())
    assert config["uncertainty"] == {
        "departure": "normal",
        "departure_mean_s": 0.0,
        "departure_sd_s": 15.0,
        "speed_factor_sd": 0.03,
        "label": "departures normal(0, 15 s), speed ±3%",
    }

    # Same seed, another folder: the same numbers; the same folder again: nothing computed.
    again = run_cli([*DCB7, *NOISE, "--out", str(tmp_path / "again")], capsys)
    assert again.code == 0, again.err + again.out
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "again" / "episodes.csv"), noisy_rows)
    before = (noisy_out / "episodes.csv").read_bytes()
    assert run_cli([*DCB7, *NOISE, "--out", str(noisy_out)], capsys).code == 0
    assert (noisy_out / "episodes.csv").read_bytes() == before


def test_failed_task_is_named_and_the_rest_kept(tmp_path, capsys, monkeypatch):
    from deconflict.experiments import runner

    real = runner.simulate_task

    def crash_rule(task):
        if task.config.tactical == "rule":
            raise RuntimeError("simulated worker crash")
        return real(task)

    monkeypatch.setattr(runner, "simulate_task", crash_rule)
    out = tmp_path / "sweep"
    args = [
        "experiment",
        "capacity-sweep",
        "--capacities",
        "2",
        "--tactical",
        "none,rule",
        "--runs",
        "2",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    res = run_cli(args, capsys)
    assert res.code == 1, res.err + res.out
    text = flat(res.out)
    name = "rule+DCB C=2, high demand, runs 0-1 (root seed 0)"
    assert "1 task(s) failed" in text and f"failed: {name}" in text
    assert "simulated worker crash" in text
    failures = json.loads((out / "failures.json").read_text())
    assert [(f["task"], f["root_seed"], f["first_run"], f["runs"]) for f in failures] == [
        (name, 0, 0, 2)
    ]
    assert "tactical=rule" in failures[0]["config"]
    # The other configuration's results are kept and summarised.
    assert set(pd.read_csv(out / "episodes.csv")["method"]) == {"DCB C=2"}
    assert list(pd.read_csv(out / "capacity_sweep.csv")["tactical"]) == ["none"]

    # Once the cause is gone, the same command retries only the failed task.
    monkeypatch.setattr(runner, "simulate_task", real)
    again = run_cli(args, capsys)
    assert again.code == 0, again.err + again.out
    assert not (out / "failures.json").exists()
    episodes = pd.read_csv(out / "episodes.csv")
    assert len(episodes) == 4 and set(episodes["method"]) == {"DCB C=2", "rule+DCB C=2"}


def test_capacity_sweep_with_the_heuristic_planner(tmp_path, capsys):
    """--dcb-method heuristic plans every point online; the folder records it, so the MILP
    sweep into the same folder is refused instead of mixed in."""
    out = tmp_path / "sweep"
    args = ["experiment", "capacity-sweep", "--capacities", "3", "--tactical", "none"]
    args += ["--runs", "2", "--workers", "1", "--out", str(out)]
    res = run_cli([*args, "--dcb-method", "heuristic"], capsys)
    assert res.code == 0, res.err + res.out
    assert set(pd.read_csv(out / "episodes.csv")["method"]) == {"DCB-heuristic C=3"}
    config = json.loads((out / "capacity-sweep.config.json").read_text())
    assert config["dcb_method"] == "heuristic"
    assert "heuristic" in (out / "study.toml").read_text()
    table = pd.read_csv(out / "capacity_sweep.csv")
    assert list(table["capacity"]) == [3] and list(table["runs"]) == [2]
    milp = run_cli(args, capsys)
    assert milp.code == 2, milp.err + milp.out


def test_corrupt_model_fails_before_any_simulation(tmp_path, capsys):
    model = tmp_path / "policy.pt"
    model.write_bytes(b"not a model")
    out = tmp_path / "sweep"
    res = run_cli(
        [
            "experiment",
            "capacity-sweep",
            "--capacities",
            "2",
            "--tactical",
            "marl",
            "--runs",
            "2",
            "--workers",
            "1",
            "--model",
            str(model),
            "--out",
            str(out),
        ],
        capsys,
    )
    assert res.code == 2, res.err + res.out
    assert "policy.pt" in flat(res.err)
    assert not (out / "episodes.csv").exists()


def test_pmac(tmp_path, capsys):
    out = tmp_path / "pmac"
    res = run_cli(
        ["experiment", "pmac", "--runs", "20", "--workers", "1", "--out", str(out)], capsys
    )
    assert res.code == 0, res.err + res.out
    assert "encounter (default)" in flat(res.out)
    est = json.loads((out / "pmac.json").read_text())
    assert est["runs"] == 20 and est["scenario"] == "icm-paper-v1"
    enc = est["bases"]["encounter"]
    assert enc["nmac"] > 0
    assert est["p_mac_given_nmac"] == pytest.approx(est["mac_encounters"] / enc["nmac"])
    assert est["ci95_low"] <= est["p_mac_given_nmac"] <= est["ci95_high"]
    assert f"{est['p_mac_given_nmac']:.4g}" in res.out
    for b in est["bases"].values():
        assert b["mac"] == est["mac_encounters"]
    assert len(pd.read_csv(out / "episodes.csv")) == 20


@pytest.mark.parametrize(
    "args, message",
    [
        (["experiment", "capacity-sweep", "--capacities", "5-2"], "capacity range '5-2' is empty"),
        (["experiment", "capacity-sweep", "--capacities", "abc"], "'abc' is not a number"),
        (["experiment", "capacity-sweep", "--capacities", "0-3"], "capacities must be >= 1"),
        (["experiment", "capacity-sweep", "--runs", "0"], "--runs must be >= 1 (got 0)"),
        (
            ["experiment", "capacity-sweep", "--tactical", "none,nope"],
            "unknown tactical method 'nope'",
        ),
        (
            ["experiment", "capacity-sweep", "--model", "no/such/policy.pt"],
            "model file 'no/such/policy.pt' does not exist",
        ),
        (["experiment", "capacity-sweep", "--chunk", "0"], "--chunk must be >= 1 (got 0)"),
        (["experiment", "capacity-sweep", "--p-mac", "lots"], "--p-mac 'lots': give a number"),
        (
            ["experiment", "comparison", "--levels", "high,extreme"],
            "unknown demand level 'extreme'",
        ),
        (["experiment", "comparison", "--backend", "spark"], "unknown backend 'spark'"),
        (["experiment", "comparison", "--workers", "0"], "--workers must be >= 1 (got 0)"),
        (
            ["experiment", "comparison", "--address", "127.0.0.1:6379"],
            "--address is for --backend ray",
        ),
        (["experiment", "pmac", "--runs", "0"], "--runs must be >= 1 (got 0)"),
        (
            ["experiment", "pmac", "--backend", "ray", "--address", "somewhere"],
            "Ray address 'somewhere' is not host:port",
        ),
        (["reproduce", "--runs", "0"], "--runs must be >= 1 (got 0)"),
        (
            ["experiment", "capacity-sweep", "--generator", "gravity"],
            "unknown demand generator 'gravity' (--generator)",
        ),
        (  # refused before any task runs, not as a failed task
            ["experiment", "comparison", "--generator", "od", "--levels", "high"],
            "'icm-paper-v1' has no <name>.demand.toml",
        ),
        (
            ["experiment", "capacity-sweep", "--departure-error", "gauss:3"],
            "--departure-error 'gauss:3': write DIST:SD or DIST:MEAN:SD",
        ),
        (
            ["experiment", "comparison", "--departure-error", "normal:-5"],
            "departure_sd_s (--departure-error SD) must be >= 0 s (got -5.0)",
        ),
        (
            ["experiment", "pmac", "--speed-factor-sd", "-0.1"],
            "speed_factor_sd (--speed-factor-sd) must be in [0, 0.5] (got -0.1)",
        ),
        (
            ["reproduce", "--speed-factor-sd", "nan"],
            "speed_factor_sd (--speed-factor-sd) must be in [0, 0.5] (got nan)",
        ),
    ],
)
def test_bad_options_exit_2(tmp_path, capsys, args, message):
    res = run_cli([*args, "--out", str(tmp_path / "x")], capsys)
    assert res.code == 2, res.err + res.out
    assert message in flat(res.err)
    assert "Traceback" not in res.err


def test_unreachable_ray_cluster_fails_fast(tmp_path, capsys):
    t0 = time.perf_counter()
    res = run_cli(
        [
            "experiment",
            "capacity-sweep",
            "--capacities",
            "2",
            "--runs",
            "2",
            "--backend",
            "ray",
            "--address",
            "127.0.0.1:1",
            "--out",
            str(tmp_path / "x"),
        ],
        capsys,
    )
    assert res.code == 2, res.err + res.out
    assert "cannot reach a Ray cluster at '127.0.0.1:1'" in flat(res.err)
    assert "ray start --head" in flat(res.err)
    assert time.perf_counter() - t0 < 15
    assert not (tmp_path / "x" / "episodes.csv").exists()


def test_report_only_needs_results(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    res = run_cli(["reproduce", "--report-only", "--out", str(empty)], capsys)
    assert res.code == 2, res.err + res.out
    text = flat(res.err)
    assert "not a finished reproduction: missing reproduce.json" in text
    assert "run `deconflict reproduce --out` on it again" in text
    assert not (empty / "report.md").exists()


def test_reproduce_rejects_a_folder_that_is_not_a_training_run(tmp_path, capsys):
    res = run_cli(
        ["reproduce", "--training-run", str(tmp_path), "--out", str(tmp_path / "r")], capsys
    )
    assert res.code == 2
    assert "not a training run (no log.csv)" in flat(res.err)

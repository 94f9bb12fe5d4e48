"""Bad input never gives a traceback (reliability issue): every numeric option is range-checked
(with its range in --help), options that do nothing in the chosen mode are refused, every kind
of bad --out is a clear error, and unexpected errors and Ctrl-C end with one short message."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import typer

from deconflict.cli import app, register_all
from tests.cli_helpers import run_cli

T = "{tmp}"  # replaced by the test's folder

# (arguments, text the message must contain: the option)
BAD_OPTIONS: list[tuple[list[str], str]] = [
    # simulate: ranges (the ExperimentConfig / SimConfig / options dataclasses hold them too)
    (["simulate", "--seed", "-1"], "--seed"),
    (["simulate", "--separation", "1e300"], "--separation"),
    (["simulate", "--separation", "-1"], "--separation"),
    (["simulate", "--separation", "nan"], "--separation"),
    (["simulate", "--strategic", "milp", "--capacity", "3", "--window", "0"], "--window"),
    (["simulate", "--strategic", "milp", "--capacity", "3", "--window", "inf"], "--window"),
    (["simulate", "--strategic", "milp", "--time-limit", "0"], "--time-limit"),
    (["simulate", "--strategic", "milp", "--time-limit", "inf"], "--time-limit"),
    (["simulate", "--obs-range", "0"], "--obs-range"),
    (["simulate", "--obs-range", "inf"], "--obs-range"),
    (["simulate", "--tactical", "rule", "--d-ls", "-5"], "--d-ls"),
    (["simulate", "--tactical", "rule", "--d-hs", "nan"], "--d-hs"),
    (["simulate", "--dt", "0"], "--dt"),
    (["simulate", "--dt", "1e9"], "--dt"),
    (["simulate", "--decision-interval", "0"], "--decision-interval"),
    (["simulate", "--decision-interval", "inf"], "--decision-interval"),
    (["simulate", "--decision-interval", "2.5"], "--decision-interval"),
    (["simulate", "--beta", "0"], "--beta"),
    (["simulate", "--beta", "2"], "--beta"),
    (["simulate", "--batch-size", "0"], "--batch-size"),
    (["simulate", "--runs", "0"], "--runs"),
    (["simulate", "--runs", "-3"], "--runs"),
    (["simulate", "--runs", "auto", "--max-runs", "0"], "--max-runs"),
    (["simulate", "--runs", "auto", "--max-runs", "60", "--auto-step", "0"], "--auto-step"),
    (["simulate", "--flights-per-route", "0"], "--flights-per-route"),
    (["simulate", "--flights-per-route", "10000000"], "--flights-per-route"),
    (["simulate", "--interval", "0"], "--interval"),
    (["simulate", "--interval", "nan"], "--interval"),
    (["simulate", "--strategic", "milp", "--capacity", "0"], "--capacity"),
    # simulate: options that would do nothing in the chosen mode
    (["simulate", "--d-ls", "500"], "--d-ls"),
    (["simulate", "--tactical", "marl", "--d-hs", "1200"], "--d-hs"),
    (["simulate", "--rule-preset", "paper"], "--rule-preset"),
    (
        ["simulate", "--strategic", "heuristic", "--capacity", "3", "--time-limit", "5"],
        "--time-limit",
    ),
    (["simulate", "--interval", "40", "--level", "high"], "--interval"),
    (["simulate", "--level", "low", "--interval", "40"], "--interval"),
    (["simulate", "--max-runs", "60"], "--max-runs"),
    (["simulate", "--auto-step", "10"], "--auto-step"),
    (["simulate", "--window", "100"], "--window"),
    (["simulate", "--eta-mode", "paper"], "--eta-mode"),
    (["simulate", "--model", "x.pt"], "--model"),
    # plan
    (["plan", "--seed", "-1"], "--seed"),
    (["plan", "--method", "heuristic", "--capacity", "3", "--separation", "1e300"], "--separation"),
    (["plan", "--time-limit", "-1"], "--time-limit"),
    (["plan", "--mip-gap", "1"], "--mip-gap"),
    (["plan", "--mip-gap", "nan"], "--mip-gap"),
    (["plan", "--capacity", "3", "--window", "0"], "--window"),
    (["plan", "--capacity", "0"], "--capacity"),
    (["plan", "--flights-per-route", "0"], "--flights-per-route"),
    (["plan", "--interval", "-5"], "--interval"),
    (["plan", "--method", "heuristic", "--capacity", "3", "--time-limit", "5"], "--time-limit"),
    (["plan", "--method", "heuristic", "--capacity", "3", "--mip-gap", "0.1"], "--mip-gap"),
    (["plan", "--level", "low", "--interval", "30"], "--interval"),
    # demand
    (["demand", "--seed", "-1", "--out", f"{T}/d.csv"], "--seed"),
    (["demand", "--flights-per-route", "0", "--out", f"{T}/d.csv"], "--flights-per-route"),
    (["demand", "--interval", "inf", "--out", f"{T}/d.csv"], "--interval"),
    (["demand", "--interval", "40", "--level", "low", "--out", f"{T}/d.csv"], "--interval"),
    # train (PPOConfig, RewardWeights and TrainConfig hold the same checks)
    (["train", "--out", f"{T}/t", "--ppo", "learning_rate=-1"], "--ppo learning_rate"),
    (["train", "--out", f"{T}/t", "--ppo", "gamma=2"], "--ppo gamma"),
    (["train", "--out", f"{T}/t", "--ppo", "gae_lambda=-0.1"], "--ppo gae_lambda"),
    (["train", "--out", f"{T}/t", "--ppo", "clip_coef=0"], "--ppo clip_coef"),
    (["train", "--out", f"{T}/t", "--ppo", "update_epochs=0"], "--ppo update_epochs"),
    (["train", "--out", f"{T}/t", "--ppo", "minibatch_size=0"], "--ppo minibatch_size"),
    (["train", "--out", f"{T}/t", "--ppo", "max_grad_norm=nan"], "--ppo max_grad_norm"),
    (["train", "--out", f"{T}/t", "--ppo", "target_kl=0"], "--ppo target_kl"),
    (["train", "--out", f"{T}/t", "--ppo", "ent_coef=-1"], "--ppo ent_coef"),
    (["train", "--out", f"{T}/t", "--ppo", "ent_coef_final=11"], "--ppo ent_coef_final"),
    (["train", "--out", f"{T}/t", "--heldout-episodes", "-1"], "--heldout-episodes"),
    (["train", "--out", f"{T}/t", "--heldout-capacity", "7,7"], "--heldout-capacity"),
    (["train", "--out", f"{T}/t", "--heldout-capacity", "0"], "--heldout-capacity"),
    (["train", "--out", f"{T}/t", "--seeds", "0,1,0"], "--seeds"),
    (["train", "--out", f"{T}/t", "--seeds", "0"], "--seeds"),
    (["train", "--out", f"{T}/t", "--seeds", "two"], "--seeds"),
    (["train", "--out", f"{T}/t", "--seeds", "2", "--heldout-episodes", "0"], "--seeds"),
    (["train", "--out", f"{T}/t", "--init-model", "no-such-model"], "--init-model"),
    (["train", "--out", f"{T}/t", "--init-model", "marl-c7", "--detection", "all"], "--init-model"),
    (["train", "--out", f"{T}/t", "--init-model", "marl-c7", "--dt", "0.5"], "--init-model"),
    (["train", "--resume", f"{T}/t", "--init-model", "marl-c7"], "--init-model"),
    (["train", "--out", f"{T}/t", "--reward", "alpha=-1"], "--reward alpha"),
    (["train", "--out", f"{T}/t", "--reward", "nmac_m=0"], "--reward nmac_m"),
    (["train", "--out", f"{T}/t", "--reward", "nmac_m=600"], "--reward nmac_m"),
    (["train", "--out", f"{T}/t", "--reward", "nmac_interval=maybe"], "--reward nmac_interval"),
    (
        ["train", "--out", f"{T}/t", "--reward", "nmac_interval=true", "--reward", "nmac_m=200"],
        "--reward nmac_m",
    ),
    (["train", "--out", f"{T}/t", "--eval-every", "0"], "--eval-every"),
    (["train", "--out", f"{T}/t", "--episodes", "0"], "--episodes"),
    (["train", "--out", f"{T}/t", "--episodes-per-update", "0"], "--episodes-per-update"),
    (["train", "--out", f"{T}/t", "--pool-size", "0"], "--pool-size"),
    (["train", "--out", f"{T}/t", "--eval-episodes", "0"], "--eval-episodes"),
    (["train", "--out", f"{T}/t", "--seed", "-1"], "--seed"),
    (["train", "--out", f"{T}/t", "--threads", "0"], "--threads"),
    (["train", "--out", f"{T}/t", "--capacity", "0"], "--capacity"),
    (["train", "--out", f"{T}/t", "--resume", f"{T}"], "--resume"),
    # experiment and reproduce
    (["experiment", "capacity-sweep", "--runs", "0"], "--runs"),
    (["experiment", "capacity-sweep", "--dcb-method", "separation"], "--dcb-method"),
    (["experiment", "comparison", "--chunk", "0"], "--chunk"),
    (["experiment", "pmac", "--workers", "0"], "--workers"),
    (["experiment", "capacity-sweep", "--pmac-runs", "0"], "--pmac-runs"),
    (["experiment", "comparison", "--pmac-runs", "50"], "--pmac-runs"),
    (["experiment", "pmac", "--seed", "-1"], "--seed"),
    (["experiment", "speed-curves", "--run", "-1"], "--run"),
    (["experiment", "speed-curves", "--aircraft", "0"], "--aircraft"),
    (["experiment", "pmac", "--address", "host:1", "--out", f"{T}/p"], "--address"),
    (["reproduce", "--runs", "0"], "--runs"),
    (["reproduce", "--seed", "-1"], "--seed"),
    (["reproduce", "--chunk", "0"], "--chunk"),
    # replay and plot
    (["replay", T, "--episode", "-1"], "--episode"),
    (["replay", T, "--every", "0"], "--every"),
    (["replay", T, "--fps", "0"], "--fps"),
    (["replay", T, "--trail", "-1"], "--trail"),
    (["plot", "speed-curves", T, "--aircraft", "0"], "--aircraft"),
    (["plot", "speed-curves", T, "--episode", "-1"], "--episode"),
    (["plot", "learning-curves", T, "--window", "0"], "--window"),
]


def _fill(args: list[str], tmp: Path) -> list[str]:
    return [a.replace(T, str(tmp)) for a in args]


def test_the_table_is_large():
    assert len(BAD_OPTIONS) >= 60


@pytest.mark.parametrize(("args", "option"), BAD_OPTIONS, ids=lambda v: " ".join(v)[:60])
def test_bad_option_exits_2_naming_it(args, option, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    res = run_cli(_fill(args, tmp_path), capsys)
    text = res.out + res.err
    assert res.code == 2, text
    assert option in text, text
    assert "Traceback" not in text
    assert not (tmp_path / "t").exists()  # nothing started: the run folder was not made


def _numeric_options() -> list[tuple[str, Any]]:
    """(command, option) of every int or float option of every command (typer vendors its
    own click, so this goes by duck type)."""
    register_all()
    found = []

    def walk(prefix: str, command: Any) -> None:
        if hasattr(command, "list_commands"):
            ctx = command.make_context(prefix or "deconflict", [], resilient_parsing=True)
            for name in command.list_commands(ctx):
                walk(f"{prefix} {name}".strip(), command.get_command(ctx, name))
            return
        for param in command.params:
            kind = param.bare_type() if hasattr(param, "bare_type") else param.type.name
            if param.param_type_name == "option" and kind in ("int", "float", "integer"):
                found.append((prefix, param))

    walk("", typer.main.get_group(app))
    return found


def test_every_numeric_option_states_its_range_in_help():
    options = _numeric_options()
    assert len(options) > 40  # every command was visited
    missing = [f"{cmd} {p.opts[0]}" for cmd, p in options if "Range:" not in (p.help or "")]
    assert missing == []


# --------------------------------------------------------------------------- --out


def _bad_outputs(tmp: Path) -> list[tuple[list[str], str]]:
    afile = tmp / "afile.txt"
    afile.write_text("x")
    folder = tmp / "folder"
    folder.mkdir()
    (folder / "log.csv").write_text("update\n")
    return [
        (["demand", "--out", str(folder)], "is a folder"),
        (["demand", "--out", str(afile / "x.csv")], "is a file, not a folder"),
        (["demand", "--out", "/dev/null/x"], "is a file, not a folder"),
        (["demand", "--out", str(tmp / "missing" / "x.csv")], "does not exist"),
        (["plan", "--out", str(folder)], "is a folder"),
        (["plan", "--out", str(afile / "plan.csv")], "is a file, not a folder"),
        (["plan", "--plot", str(tmp / "x.xyz")], "unknown format"),
        (["plan", "--plot", str(folder)], "is a folder"),
        (["plot", "speed-curves", str(folder), "--out", str(tmp / "x.xyz")], "unknown format"),
        (["plot", "learning-curves", str(folder), "--out", "/dev/null/x.png"], "is a file"),
        (["replay", str(folder), "--out", str(tmp / "x.mp4")], "unknown format"),
        (["experiment", "pmac", "--out", str(afile)], "is a file, not a folder"),
        (["experiment", "comparison", "--out", str(afile / "sub")], "is a file, not a folder"),
        (["reproduce", "--out", "/dev/null/x"], "is a file, not a folder"),
        (["train", "--out", str(afile)], "is a file, not a folder"),
        (["train", "--out", "/dev/null/x"], "is a file, not a folder"),
    ]


@pytest.mark.parametrize("case", range(16))
def test_bad_out_paths_are_clear_errors(case, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    args, message = _bad_outputs(tmp_path)[case]
    res = run_cli(args, capsys)
    text = res.out + res.err
    assert res.code == 2, text
    assert message in text and ("--out" in text or "--plot" in text), text
    assert "Traceback" not in text


@pytest.mark.parametrize(
    "args",
    [
        ["demand", "--out", "{ro}/d.csv"],
        ["train", "--out", "{ro}/run"],
        ["experiment", "pmac", "--out", "{ro}/p"],
    ],
)
def test_read_only_folder_is_refused(args, tmp_path, monkeypatch, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    if os.access(ro, os.W_OK):  # root ignores the mode: pretend the folder is read-only
        real = os.access
        monkeypatch.setattr(
            "deconflict.cli.common.os.access",
            lambda p, mode: False if Path(p) == ro else real(p, mode),
        )
    res = run_cli([a.replace("{ro}", str(ro)) for a in args], capsys)
    ro.chmod(0o755)
    assert res.code == 2, res.err
    assert "not writable" in res.err and "--out" in res.err


# --------------------------------------------------------------------------- crashes, Ctrl-C


def _fail_with(monkeypatch, exc: BaseException) -> None:
    import deconflict.cli.demand

    def boom(name: str):
        raise exc

    monkeypatch.setattr(deconflict.cli.demand, "scenario", boom)


def test_unexpected_error_saves_its_traceback_and_exits_1(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    _fail_with(monkeypatch, ZeroDivisionError("a bug in here"))
    res = run_cli(["demand", "--out", str(tmp_path / "d.csv")], capsys)
    assert res.code == 1
    assert "Traceback" not in res.out + res.err
    assert "unexpected internal error (ZeroDivisionError: a bug in here)" in res.err
    saved = list((tmp_path / "cache" / "deconflict" / "crashes").glob("traceback-*.txt"))
    assert len(saved) == 1 and str(saved[0]) in res.err.replace("\n", "")
    text = saved[0].read_text()
    assert "Traceback (most recent call last)" in text and "a bug in here" in text


def test_ctrl_c_says_interrupted_and_exits_130(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    _fail_with(monkeypatch, KeyboardInterrupt())
    res = run_cli(["demand", "--out", str(tmp_path / "d.csv")], capsys)
    assert res.code == 130
    assert "interrupted" in res.err and len(res.err.strip().splitlines()) <= 2
    assert "Traceback" not in res.out + res.err
    assert not (tmp_path / "cache").exists()  # an interrupt is no crash


# --------------------------------------------------------------------------- big inputs


def test_huge_batch_is_refused_before_allocating():
    from deconflict.errors import InputError
    from deconflict.sim.separation import DenseSeparationMonitor, pair_memory_bytes

    assert pair_memory_bytes(1, 1_000_000, 3) > 900 * 2**30
    with pytest.raises(InputError, match=r"GiB.*--flights-per-route.*--batch-size"):
        DenseSeparationMonitor(1, 1_000_000, (500.0, 150.0, 10.0))


def test_demand_too_large_for_the_memory_limit_is_refused_before_any_work(monkeypatch):
    from deconflict.airspace import load_scenario
    from deconflict.demand import Schedule
    from deconflict.errors import InputError
    from deconflict.sim import Episode, Simulator
    from deconflict.sim.memory import flight_memory_bytes

    monkeypatch.setenv("DECONFLICT_PAIR_MEMORY_GIB", "1")
    n = 2_000_000  # about 8 GB of flights at about 4 kB each: over 1 GiB
    assert flight_memory_bytes(1, n, slots=False) > 2**30
    schedule = Schedule(
        flight_id=np.zeros(n, dtype=object),
        route=np.zeros(n, dtype=np.int64),
        scheduled_departure_s=np.zeros(n),
        cruise_speed_mps=np.full(n, 30.0),
    )
    sim = Simulator(load_scenario("icm-paper-v1"))
    with pytest.raises(InputError, match=r"2,000,000 flights.*GiB.*split the demand file"):
        sim.run([Episode(schedule, np.zeros(n))])


def test_demand_file_too_large_for_the_memory_limit_exits_2_before_reading(
    tmp_path, monkeypatch, capsys
):
    from deconflict.demand import files

    monkeypatch.setenv("DECONFLICT_PAIR_MEMORY_GIB", "0.001")  # about 1 MB: some 220 flights
    path = tmp_path / "day.csv"
    rows = [f"F{k},R1,{k}.0" for k in range(2000)]
    path.write_text("flight_id,route,scheduled_departure_s\n" + "\n".join(rows) + "\n")

    def never(*args, **kwargs):
        raise AssertionError("the demand file was read")

    monkeypatch.setattr(files, "_read_rows", never)
    res = run_cli(["simulate", "--demand", str(path), "--out", str(tmp_path / "r")], capsys)
    assert res.code == 2, res.err
    assert "day.csv" in res.err and "2,000 flights" in res.err and "split the demand" in res.err
    assert "Traceback" not in res.out + res.err
    assert not (tmp_path / "r").exists()


def test_simulate_over_the_memory_limit_exits_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("DECONFLICT_PAIR_MEMORY_GIB", "0.0001")  # about 100 kB
    res = run_cli(
        ["simulate", "--runs", "2", "--flights-per-route", "40", "--out", str(tmp_path / "r")],
        capsys,
    )
    assert res.code == 2, res.err
    assert "GiB" in res.err and "--batch-size" in res.err
    assert "Traceback" not in res.out + res.err


# --------------------------------------------------------------------------- model files


def _shipped():
    from deconflict.rl.inference import resolve_model
    from deconflict.rl.model import load_model

    return load_model(resolve_model(None))


def test_model_with_nan_weights_is_refused(tmp_path, capsys):
    import torch

    from deconflict.errors import InputError
    from deconflict.rl.model import load_model, save_model

    net, spec, _ = _shipped()
    with torch.no_grad():
        next(iter(net.parameters()))[0] = float("nan")
    bad = tmp_path / "nan.pt"
    save_model(bad, net, spec)
    with pytest.raises(InputError, match="NaN or infinite"):
        load_model(bad)
    res = run_cli(["simulate", "--runs", "1", "--tactical", "marl", "--model", str(bad)], capsys)
    assert res.code == 2 and "NaN" in res.err and "Traceback" not in res.err


class _Evil:
    def __reduce__(self):
        return (os.system, ("echo pwned",))


def test_malicious_pickle_gets_one_line(tmp_path, capsys):
    import torch

    from deconflict.errors import InputError
    from deconflict.rl.model import load_model

    evil = tmp_path / "evil.pt"
    torch.save({"format": "deconflict-marl-model-v1", "x": _Evil()}, evil, pickle_protocol=2)
    with pytest.raises(InputError) as info:
        load_model(evil)
    message = str(info.value)
    assert "pickled" in message and "\n" not in message
    assert "weights_only" not in message
    res = run_cli(["simulate", "--runs", "1", "--tactical", "marl", "--model", str(evil)], capsys)
    assert res.code == 2 and len(res.err.strip().splitlines()) == 1, res.err


def _tiny_run(folder: Path) -> None:
    import json

    from deconflict.rl.train import TrainConfig

    folder.mkdir()
    cfg = TrainConfig(
        capacity=None, episodes=2, episodes_per_update=1, pool_size=2, eval_episodes=1
    )
    (folder / "config.json").write_text(json.dumps({"train": cfg.to_json()}))


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        ("checkpoint", "not a readable training checkpoint"),
        ("json", "cannot read the run's configuration"),
        ("config", "not a valid training configuration"),
        ("range", "--eval-every"),
        ("pickle", "pickled"),
    ],
)
def test_corrupt_resume_is_a_clear_error(damage, message, tmp_path, capsys):
    run = tmp_path / "run"
    _tiny_run(run)
    if damage == "checkpoint":
        (run / "checkpoint.pt").write_bytes(b"\x80\x02garbage")
    elif damage == "json":
        (run / "config.json").write_text("{not json")
    elif damage == "config":
        (run / "config.json").write_text('{"train": {"ppo": {}, "reward": {}, "bogus": 1}}')
    elif damage == "range":
        text = (run / "config.json").read_text().replace('"eval_every": 10', '"eval_every": 0')
        (run / "config.json").write_text(text)
    else:
        import torch

        torch.save({"update": _Evil()}, run / "checkpoint.pt")
    res = run_cli(["train", "--resume", str(run)], capsys)
    assert res.code == 2, res.err
    assert message in res.err and "Traceback" not in res.out + res.err

"""Training through the real CLI: save, exact resume, evaluate; model files; the env API."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pandas as pd
import pytest
import torch

from deconflict.errors import InputError
from deconflict.rl.model import load_model
from tests.cli_helpers import run_cli

TINY = [
    "--capacity",
    "none",
    "--episodes-per-update",
    "4",
    "--pool-size",
    "6",
    "--eval-every",
    "2",
    "--eval-episodes",
    "3",
    "--heldout-episodes",
    "2",
    "--heldout-capacity",
    "none",
]


def train(capsys, *args: str) -> None:
    res = run_cli(["train", *args], capsys)
    assert res.code == 0, res.err


@pytest.mark.parametrize("pipeline", ["--pipeline", "--no-pipeline"])
def test_train_save_resume_is_exact(tmp_path, capsys, pipeline):
    # Pipelined: the checkpoint holds the in-flight rollout request (tables, seed, weights),
    # so the resumed run re-flies it and matches the uninterrupted one bit for bit.
    straight, split = tmp_path / "straight", tmp_path / "split"
    train(capsys, *TINY, pipeline, "--episodes", "12", "--out", str(straight))
    train(capsys, *TINY, pipeline, "--episodes", "8", "--out", str(split))
    train(capsys, "--resume", str(split), "--episodes", "12")
    a, _, _ = load_model(straight / "last.pt")
    b, _, _ = load_model(split / "last.pt")
    for (name, pa), pb in zip(a.state_dict().items(), b.state_dict().values(), strict=True):
        torch.testing.assert_close(pa, pb, msg=name)
    log_a = pd.read_csv(straight / "log.csv")
    log_b = pd.read_csv(split / "log.csv")
    assert log_a["update"].tolist() == log_b["update"].tolist() == [0, 1, 2]
    pd.testing.assert_series_equal(log_a["reward_per_agent"], log_b["reward_per_agent"])
    for col in (
        "reward_safety_nmac",
        "reward_time_step",
        "reward_time_delay",
        "reward_action",
        "nmac_per_episode",
        "lowc_per_episode",
        "policy_loss",
        "value_loss",
        "approx_kl",
        "entropy",
    ):
        assert col in log_a
    assert (straight / "best.pt").exists()
    config = json.loads((straight / "config.json").read_text())
    assert config["train"]["capacity"] is None
    assert config["train"]["pipeline"] is (pipeline == "--pipeline")


def test_trained_model_evaluates_through_simulate(tmp_path, capsys):
    run = tmp_path / "run"
    overrides = ["--reward", "delay_penalty=0.1", "--ppo", "update_epochs=1"]
    overrides.append("--no-retire-overtime")
    train(capsys, *TINY, "--episodes", "4", *overrides, "--out", str(run))
    config = json.loads((run / "config.json").read_text())["train"]
    assert config["reward"]["delay_penalty"] == 0.1 and config["ppo"]["update_epochs"] == 1
    assert config["retire_overtime"] is False
    res = run_cli(
        [
            "simulate",
            "--runs",
            "2",
            "--tactical",
            "marl",
            "--model",
            str(run / "best.pt"),
            "--json",
            "--out",
            str(tmp_path / "eval"),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    summary = json.loads(res.out)
    # it flew the trained file, every flight, to finite numbers
    config = json.loads((tmp_path / "eval" / "config.json").read_text())
    assert config["tactical"]["method"] == "marl"
    assert config["tactical"]["model"] == str(run / "best.pt")
    assert summary["runs"] == 2 and summary["flights"] == 30
    assert summary["unfinished_flights"] == 0
    assert all(summary[k] == summary[k] for k in ("alerts_per_flight", "airborne_delay_s"))


def test_resume_without_run_and_existing_run(tmp_path, capsys):
    res = run_cli(["train", "--resume", str(tmp_path / "nothing")], capsys)
    assert res.code == 2 and "no config.json" in res.err
    run = tmp_path / "run"
    train(capsys, *TINY, "--episodes", "4", "--out", str(run))
    res = run_cli(["train", *TINY, "--out", str(run)], capsys)
    assert res.code == 2 and "--resume" in res.err
    res = run_cli(["train", "--resume", str(run), "--reward", "alpha=0.2"], capsys)
    assert res.code == 2 and "a resumed run keeps its own" in res.err
    res = run_cli(["train", *TINY, "--reward", "eta=1", "--out", str(tmp_path / "new")], capsys)
    assert res.code == 2 and "delay_penalty" in res.err  # the message lists the names


def test_bad_model_files(tmp_path, capsys):
    with pytest.raises(InputError, match="not found"):
        load_model(tmp_path / "missing.pt")
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a torch file")
    with pytest.raises(InputError, match="not a readable model file"):
        load_model(corrupt)
    other = tmp_path / "other.pt"
    torch.save({"format": "something-else"}, other)
    with pytest.raises(InputError, match="not a deconflict model file"):
        load_model(other)
    res = run_cli(
        [
            "simulate",
            "--runs",
            "1",
            "--tactical",
            "marl",
            "--model",
            str(corrupt),
            "--out",
            str(tmp_path / "x"),
        ],
        capsys,
    )
    assert res.code == 2 and "corrupt.pt" in res.err


def test_model_for_other_features_is_refused(tmp_path, capsys):
    run = tmp_path / "run"
    train(capsys, *TINY, "--episodes", "4", "--out", str(run))
    data = torch.load(run / "best.pt", weights_only=True)
    data["intruder_features"] = data["intruder_features"][:-1]
    torch.save(data, tmp_path / "old.pt")
    with pytest.raises(InputError, match="trained for observation features"):
        load_model(tmp_path / "old.pt")
    res = run_cli(
        [
            "simulate",
            "--runs",
            "1",
            "--tactical",
            "marl",
            "--model",
            str(run / "best.pt"),
            "--detection",
            "all",
            "--out",
            str(tmp_path / "y"),
        ],
        capsys,
    )
    assert res.code == 2 and "trained with --detection forward" in res.err


def test_parallel_env_passes_pettingzoo_api_test():
    from pettingzoo.test import parallel_api_test

    from deconflict.rl.env import DeconflictParallelEnv

    env = DeconflictParallelEnv(flights_per_route=4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the API test reports contract slips as warnings
        parallel_api_test(env, num_cycles=1000)


def test_env_rewards_and_agents_follow_flights():
    from deconflict.rl.env import DeconflictParallelEnv

    env = DeconflictParallelEnv(flights_per_route=3)
    obs, _ = env.reset(seed=1)
    seen = set(env.agents)
    total_terms = 0.0
    steps = 0
    while env.agents:
        obs, rew, term, trunc, info = env.step(dict.fromkeys(env.agents, 1))
        seen |= set(obs)
        for name, r in rew.items():
            if "reward_terms" in info[name]:
                assert r == pytest.approx(sum(info[name]["reward_terms"].values()))
                total_terms += r
        steps += 1
    assert seen == set(env.possible_agents)  # every flight appeared and left
    assert total_terms < 0  # the step penalty at least
    assert steps > 10


def test_env_pays_the_over_time_penalty_once_per_flight():
    from deconflict.rl.env import DeconflictParallelEnv
    from deconflict.rl.rewards import RewardWeights

    # T = 0.5 × nominal and everyone slows down: every flight passes T before it arrives.
    env = DeconflictParallelEnv(flights_per_route=2, reward=RewardWeights(max_time_factor=0.5))
    env.reset(seed=0)
    over: dict[str, float] = {}
    while env.agents:
        _, _, _, _, info = env.step(dict.fromkeys(env.agents, 0))
        for name, i in info.items():
            if "reward_terms" in i:
                over[name] = over.get(name, 0.0) + i["reward_terms"]["time_over"]
    assert set(over) == set(env.possible_agents)
    assert all(v == pytest.approx(-1.0) for v in over.values()), over


@pytest.mark.parametrize(
    ("name", "regime"),
    [
        ("marl-wide", []),  # the default (27 conditions from scratch): safer than none without DCB
        ("marl-c7", []),  # MILP C = 7, delay term: safer than none even without DCB
        ("marl-c7-paper", ["--strategic", "milp", "--capacity", "7"]),  # paper's reward
        ("marl-c10", []),  # trained on loose DCB: safer than no intervention without DCB
        ("marl-c7-capped", []),  # chosen on no-DCB tables too
        ("marl-c7-capped-vf", []),  # the same with a fifth of the value loss
    ],
)
def test_shipped_models_load_without_warnings_and_act(tmp_path, capsys, name, regime):
    from deconflict.rl.inference import SHIPPED_MODELS, resolve_model, shipped_model_path

    assert SHIPPED_MODELS[0] == "marl-wide"
    path = resolve_model(name)
    assert path == shipped_model_path(name) and path.is_file()
    assert path.stat().st_size < 2 * 1024 * 1024
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        net, spec, extra = load_model(path)
    assert spec.detection == "forward" and "train_config" in extra
    model = [] if name == SHIPPED_MODELS[0] else ["--model", name]  # default, or by name
    res = run_cli(
        [
            "simulate",
            "--runs",
            "3",
            *regime,
            "--tactical",
            "marl",
            *model,
            "--json",
            "--out",
            str(tmp_path / "m"),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    summary = json.loads(res.out)
    assert summary["alerts_per_flight"] > 0  # it does give advisories
    base = run_cli(
        ["simulate", "--runs", "3", *regime, "--json", "--out", str(tmp_path / "n")], capsys
    )
    assert summary["nmac_per_fh"] < json.loads(base.out)["nmac_per_fh"]


@pytest.mark.parametrize("command", [["simulate"], ["experiment", "capacity-sweep"]])
def test_model_help_names_every_shipped_policy(capsys, command):
    """The --model help is static text (no import of the models at start-up): it must keep up
    with SHIPPED_MODELS."""
    from deconflict.rl.inference import SHIPPED_MODELS

    res = run_cli([*command, "--help"], capsys)
    text = " ".join(res.out.replace("│", " ").split())
    start = text.index("--model")
    for name in SHIPPED_MODELS:
        assert name in text[start : start + 400], name


def test_city_policy_is_the_recorded_city_run():
    """marl-city.pt is the recorded city fine-tune: warm from marl-c7, on OD days of the city."""
    from deconflict.rl.inference import shipped_model_path

    _, spec, extra = load_model(shipped_model_path("marl-city"))
    cfg = json.loads(extra["train_config"])
    assert cfg["init_model"] == "marl-c7"
    assert [(m["scenario"], m["capacity"], m["generator"]) for m in cfg["mixture"]] == [
        ("dfw-city-v1", None, "od")
    ]
    _, c7, _ = load_model(shipped_model_path("marl-c7"))
    assert spec.scales == c7.scales  # the warm start kept marl-c7's feature scales


@pytest.mark.parametrize(("name", "vf_coef"), [("marl-c7-capped", 0.5), ("marl-c7-capped-vf", 0.1)])
def test_capped_policy_is_the_update_its_shipped_log_chose(name, vf_coef):
    """The capped policies are their recorded runs' best.pt: the capped selection rule, and
    the update with the lowest eval_score of the shipped log."""

    from deconflict.rl.inference import shipped_model_path

    _, _, extra = load_model(shipped_model_path(name))
    cfg = json.loads(extra["train_config"])
    assert cfg["selection_capacity"] == [7, None] and cfg["selection_cap"] == 0.025
    assert (cfg["episodes"], cfg["seed"], cfg["selection_count"]) == (14080, 0, "encounters")
    assert cfg["ppo"]["vf_coef"] == vf_coef
    log = pd.read_csv(shipped_model_path(name).with_suffix(".log.csv"))
    scored = log.dropna(subset=["eval_score"])
    assert int(extra["update"]) == int(scored.loc[scored["eval_score"].idxmin(), "update"]) + 1
    assert scored["eval_score"].min() < 1e6  # an update under the cap was kept


def test_default_policy_is_the_recorded_wide_mixture_run():
    """marl-wide.pt is the pre-registered run's best.pt (docs/data/recorded/wide-mixture/): from
    scratch over wide.toml's 27 conditions with vf_coef 0.1, the lowest eval_score of its log."""
    from deconflict.airspace.scenarios import load_scenario
    from deconflict.rl.inference import shipped_model_path
    from deconflict.rl.mixture import load_mixture

    recorded = Path(__file__).parents[2] / "docs" / "data" / "recorded" / "wide-mixture"
    _, _, extra = load_model(shipped_model_path("marl-wide"))
    cfg = json.loads(extra["train_config"])
    assert "init_model" not in cfg and cfg["ppo"]["vf_coef"] == 0.1
    assert (cfg["episodes"], cfg["seed"], cfg["dcb_method"]) == (10560, 0, "milp")
    wide = load_mixture(recorded / "wide.toml", load_scenario)
    assert [(m["scenario"], m["capacity"], m["level"], m["generator"]) for m in cfg["mixture"]] == [
        (c.scenario, c.capacity, c.level, c.generator) for c in wide
    ]
    assert [m["weight"] for m in cfg["mixture"]] == pytest.approx([c.weight for c in wide])
    log = pd.read_csv(shipped_model_path("marl-wide").with_suffix(".log.csv"))
    assert log.equals(pd.read_csv(recorded / "marl-wide" / "log.csv"))
    scored = log.dropna(subset=["eval_score"])
    assert int(extra["update"]) == int(scored.loc[scored["eval_score"].idxmin(), "update"]) + 1

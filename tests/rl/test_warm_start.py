"""Warm start (``train --init-model``): the run begins from the model's weights and scales,
records which file it began from, resumes exactly, and refuses a model that observes or
decides differently."""

from __future__ import annotations

import dataclasses
import json

import pytest
import torch

from deconflict.errors import InputError
from deconflict.rl.inference import shipped_model_path
from deconflict.rl.mixture import Condition
from deconflict.rl.model import load_model, save_model
from deconflict.rl.rollout_worker import RolloutRunner
from deconflict.rl.train import TrainConfig, Trainer
from deconflict.rl.warm_start import file_sha256


def _tiny(**kw):
    base = dict(
        capacity=None,
        episodes=4,
        episodes_per_update=2,
        pool_size=2,
        eval_every=10**9,
        eval_episodes=2,
        heldout_episodes=0,
        pipeline=False,
    )
    if "mixture" in kw:  # the mixture's conditions replace the capacity
        del base["capacity"]
    return TrainConfig(**{**base, **kw})


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_a_warm_run_starts_from_the_models_weights_and_scales_on_another_network(tmp_path):
    net, spec, _ = load_model(shipped_model_path("marl-c7"))
    cold = RolloutRunner(_tiny(scenario="merges-v1"))
    assert cold.spec.scales != spec.scales  # merges-v1 has other route lengths
    cfg = _tiny(mixture=(Condition("merges-v1", None),), init_model="marl-c7")
    trainer = Trainer(cfg, tmp_path)
    assert trainer.spec.scales == spec.scales
    assert _same(trainer.net.state_dict(), net.state_dict())
    trainer.step()  # it learns from there
    assert not _same(trainer.net.state_dict(), net.state_dict())
    trainer.close()


def test_the_config_records_the_start_and_reads_back(tmp_path):
    cfg = _tiny(init_model="marl-c7")
    data = cfg.to_json()
    assert data["init_model"] == "marl-c7"
    assert data["init_model_sha256"] == file_sha256(shipped_model_path("marl-c7"))
    assert TrainConfig.from_json(json.loads(json.dumps(data))) == cfg
    assert "init_model" not in _tiny().to_json()  # cold runs read as before the option


def test_a_warm_run_resumes_exactly(tmp_path):
    cfg = _tiny(init_model="marl-c7", episodes=6)
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
    whole = Trainer(cfg, tmp_path / "a")
    whole.train()
    first = Trainer(cfg, tmp_path / "b")
    first.step()
    first.save_checkpoint()
    again = Trainer(cfg, tmp_path / "b")
    again.load_checkpoint()
    again.train()
    assert _same(whole.net.state_dict(), again.net.state_dict())


def test_a_model_that_observes_or_decides_differently_is_refused(tmp_path):
    net, spec, _ = load_model(shipped_model_path("marl-c7"))
    for what, changed in (
        ("detection", dataclasses.replace(spec, detection="all")),
        ("decision interval", dataclasses.replace(spec, decision_interval_s=10.0)),
        ("intruders observed", dataclasses.replace(spec, k_max=4)),
    ):
        path = tmp_path / f"{changed.detection}-{changed.k_max}.pt"
        save_model(path, net, changed)
        with pytest.raises(InputError, match=f"--init-model was trained with {what}"):
            RolloutRunner(_tiny(init_model=str(path)))
    missing = "--init-model: no such model.*shipped: marl-wide, marl-c7, "
    with pytest.raises(InputError, match=missing):
        RolloutRunner(_tiny(init_model=str(tmp_path / "missing.pt")))


def test_a_warm_run_scores_its_start_first_so_best_is_never_worse_than_it(tmp_path):
    cfg = _tiny(init_model="marl-c7", episodes=4, heldout_episodes=2)
    for name in ("run", "fresh"):
        (tmp_path / name).mkdir()
    trainer = Trainer(cfg, tmp_path / "run")
    trainer.train()
    start = json.loads((tmp_path / "run" / "start_eval.json").read_text())
    assert start == Trainer(cfg, tmp_path / "fresh").evaluate(log=False)  # the initial weights
    assert trainer.best_score <= start["eval_score"]
    held = json.loads((tmp_path / "run" / "heldout.json").read_text())
    assert held["chosen_after_updates"] in (0, 2)  # the start, or the one evaluated update
    assert held["selection_score"] == trainer.best_score
    assert not (tmp_path / "fresh" / "start_eval.json").exists()


def test_a_separate_critic_run_cannot_start_from_a_shared_one_and_its_models_load(tmp_path):
    from deconflict.rl.network import AttentionActorCritic
    from deconflict.rl.ppo import PPOConfig

    separate = _tiny(ppo=PPOConfig(separate_critic=True))
    with pytest.raises(InputError, match="network.*separate_critic=False.*--ppo separate_critic"):
        RolloutRunner(dataclasses.replace(separate, init_model="marl-c7"))
    runner = RolloutRunner(separate)
    assert runner.spec.network.separate_critic
    net = AttentionActorCritic(runner.spec.network)
    save_model(tmp_path / "critic.pt", net, runner.spec)
    loaded, spec, _ = load_model(tmp_path / "critic.pt")
    assert spec == runner.spec and loaded.critic is not None
    assert _same(loaded.state_dict(), net.state_dict())

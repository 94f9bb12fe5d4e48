"""Training options: mixed-capacity pools, learning-rate annealing, the rollout pipeline."""

from __future__ import annotations

import numpy as np
import pytest

from deconflict.airspace import load_scenario
from deconflict.cli.train_parse import parse_capacity, parse_overrides
from deconflict.errors import InputError
from deconflict.rl.ppo import PPOConfig
from deconflict.rl.rewards import RewardWeights
from deconflict.rl.train import TrainConfig, Trainer, build_pool, rollout_seed
from tests.factories import resumed_after_first_update


def test_capacity_option_parses_one_value_or_a_mix():
    assert parse_capacity("10") == 10
    assert parse_capacity("none") is None
    assert parse_capacity("5,7,none") == (5, 7, None)
    for bad in ("0", "x", "5,,x", " , "):
        with pytest.raises(InputError, match="--capacity"):
            parse_capacity(bad)


def test_reward_and_ppo_overrides_convert_to_each_field_type():
    assert parse_overrides(
        RewardWeights, ["nmac_penalty=2", "step-penalty = 0.02"], "--reward"
    ) == {
        "nmac_penalty": 2.0,
        "step_penalty": 0.02,
    }
    got = parse_overrides(
        PPOConfig, ["update_epochs=8", "norm_adv=false", "target_kl=none"], "--ppo"
    )
    assert got == {"update_epochs": 8, "norm_adv": False, "target_kl": None}
    assert isinstance(got["update_epochs"], int)
    assert parse_overrides(PPOConfig, ["target_kl=0.05"], "--ppo") == {"target_kl": 0.05}
    critic = parse_overrides(PPOConfig, ["separate_critic=true"], "--ppo")
    assert critic == {"separate_critic": True}
    with pytest.raises(InputError, match="separate_critic"):
        parse_overrides(PPOConfig, ["separate_critic=maybe"], "--ppo")
    for bad, match in (
        (["nmac=2"], "NAME one of nmac_penalty"),
        (["nmac_penalty"], "NAME=VALUE"),
        (["alpha=high"], "alpha must be a number"),
    ):
        with pytest.raises(InputError, match=match):
            parse_overrides(RewardWeights, bad, "--reward")
    with pytest.raises(InputError, match="update_epochs must be an integer"):
        parse_overrides(PPOConfig, ["update_epochs=2.5"], "--ppo")


def test_mixed_pool_splits_tables_among_capacities():
    net = load_scenario("icm-paper-v1")
    cfg = TrainConfig(capacity=(2, None), dcb_method="heuristic")
    assert cfg.capacities == (2, None)
    pool = build_pool(net, cfg, seed=0, size=4)
    for k, ep in enumerate(pool):
        order = np.argsort(ep.release_s)
        gaps = np.diff(ep.release_s[order][ep.schedule.route[order] == 0])
        # C = 2 → Δ = 100 s between departures of a route; no DCB → Δ = 20 s.
        assert gaps.min() >= (100.0 if k % 2 == 0 else 20.0) - 1e-9


def test_config_round_trip_keeps_a_mix_and_old_runs_stay_sequential():
    cfg = TrainConfig(capacity=(7, 10, None), ppo=PPOConfig(anneal_lr=True))
    back = TrainConfig.from_json(cfg.to_json())
    assert back == cfg
    old = cfg.to_json()
    del old["pipeline"]
    del old["reward"]["delay_penalty"]
    restored = TrainConfig.from_json(old)
    assert restored.pipeline is False
    assert restored.reward.delay_penalty == 0.0  # runs saved before the term: paper reward
    assert TrainConfig().reward.delay_penalty == 0.05


def test_annealed_learning_rate_follows_the_update_number(tmp_path):
    cfg = TrainConfig(
        capacity=None,
        episodes=8,
        episodes_per_update=2,
        pool_size=2,
        eval_every=10**9,
        pipeline=False,
        ppo=PPOConfig(anneal_lr=True),
    )
    trainer = Trainer(cfg, tmp_path)
    rates = []
    for _ in range(3):
        trainer.step()
        rates.append(trainer.optimizer.param_groups[0]["lr"])
    assert rates == pytest.approx([1e-4 * (1 - u / 4) for u in range(3)])


def test_rollout_seeds_differ_per_update_and_are_stable():
    seeds = [rollout_seed(0, u) for u in range(50)]
    assert len(set(seeds)) == 50
    assert seeds == [rollout_seed(0, u) for u in range(50)]
    assert all(0 <= s < 2**63 for s in seeds)


def test_a_dead_rollout_worker_is_reported_and_the_run_resumes(tmp_path):
    from deconflict.rl.train import RolloutWorkerDied

    cfg = TrainConfig(
        capacity=None,
        episodes=6,
        episodes_per_update=2,
        pool_size=2,
        eval_every=10**9,
        pipeline=True,
    )
    trainer = Trainer(cfg, tmp_path)
    trainer.step()
    trainer.save_checkpoint()
    trainer._worker.kill()  # as an out-of-memory kill or a stray `kill` would
    trainer._worker.join()
    with pytest.raises(RolloutWorkerDied, match="rollout worker process died"):
        trainer.step()
    trainer.close()
    again = Trainer(cfg, tmp_path)
    again.load_checkpoint()
    assert again.update == 1
    again.step()  # re-flies the saved in-flight request in a new worker
    again.close()
    assert again.update == 2


@pytest.mark.parametrize("retire", [True, False])
def test_overtime_flights_pay_once_and_retire_or_stay_controlled(retire):
    import dataclasses

    import torch

    from deconflict.rl.network import AttentionActorCritic
    from deconflict.rl.train import RolloutRunner

    # T = 0.5 × nominal: every flight goes over time half-way along its route.
    cfg = TrainConfig(
        capacity=None,
        pool_size=2,
        retire_overtime=retire,
        reward=RewardWeights(max_time_factor=0.5),
    )
    runner = RolloutRunner(cfg)
    pool = build_pool(runner.network, cfg, seed=0, size=2)
    torch.manual_seed(0)
    roll, _ = runner.run(AttentionActorCritic(runner.spec.network), pool, torch.Generator())
    flights = sum(len(ep.release_s) for ep in pool)
    assert roll.agents == flights
    assert roll.terms["time_over"] == pytest.approx(-flights)  # paid once per flight
    assert roll.dones.sum() == flights  # each trajectory ends once
    kept = dataclasses.replace(cfg, retire_overtime=not retire)
    other, _ = RolloutRunner(kept).run(
        AttentionActorCritic(runner.spec.network), pool, torch.Generator()
    )
    # Retired flights stop deciding half-way, so they leave fewer samples.
    assert (roll.valid.sum() < other.valid.sum()) == retire


def test_training_simulator_timing_comes_from_the_config_and_goes_into_the_model():
    from deconflict.rl.train import RolloutRunner

    runner = RolloutRunner(TrainConfig(dt_s=2.0, decision_interval_s=10.0))
    assert (runner.sim_config.dt_s, runner.sim_config.decision_interval_s) == (2.0, 10.0)
    assert runner.sim_config.on_mac == "continue"
    assert (runner.spec.dt_s, runner.spec.decision_interval_s) == (2.0, 10.0)
    with pytest.raises(InputError, match="multiple of dt_s"):
        TrainConfig(dt_s=2.0, decision_interval_s=5.0)
    old = TrainConfig().to_json()
    del old["dt_s"], old["decision_interval_s"]  # a run saved before the options
    assert TrainConfig.from_json(old) == TrainConfig()


def test_remedies_resume_exactly_and_log_their_diagnostics(tmp_path):
    import pandas as pd
    import torch

    ppo = PPOConfig(norm_reward=True, clip_vloss=True, ent_coef=0.01, ent_coef_final=0.0)
    cfg = TrainConfig(
        capacity=None,
        episodes=6,
        episodes_per_update=2,
        pool_size=3,
        eval_every=10**9,
        heldout_episodes=0,
        pipeline=False,
        ppo=ppo,
    )
    straight = Trainer(cfg, tmp_path / "a")
    (tmp_path / "a").mkdir()
    straight.train()
    first, rest = resumed_after_first_update(cfg, tmp_path / "b")
    assert rest.reward_rms == first.reward_rms and rest.reward_rms.count > 0
    rest.train()
    a, b = straight.net.state_dict(), rest.net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    log = pd.read_csv(tmp_path / "a" / "log.csv")
    assert (tmp_path / "a" / "log.csv").read_bytes() == (tmp_path / "b" / "log.csv").read_bytes()
    assert log["ent_coef"].tolist() == pytest.approx([0.01, 0.005, 0.0])
    assert (log["reward_scale"] != 1.0).all()
    shares = log[["action_slow", "action_hold", "action_fast"]].sum(axis=1)
    assert shares.to_numpy() == pytest.approx(1.0)
    for col in ("explained_variance", "adv_mean", "adv_std", "epochs", "clip_frac"):
        assert log[col].notna().all(), col

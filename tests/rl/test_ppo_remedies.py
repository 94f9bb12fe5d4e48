"""The PPO diagnostics on a hand-built batch, and each remedy's code path: KL early stop,
advantage and reward normalisation, value-loss clipping, the entropy schedule, the moving
average, the adaptive step size, the annealed clip range."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import torch

from deconflict.errors import InputError
from deconflict.rl.network import AttentionActorCritic, NetworkConfig
from deconflict.rl.ppo import (
    Batch,
    PPOConfig,
    RunningMeanStd,
    adapt_lr_scale,
    batch_diagnostics,
    clip_range,
    discounted_returns,
    entropy_coef,
    kl_target,
    normalize_advantages,
    ppo_update,
    scale_rewards,
    step_size,
)
from tests.factories import resumed_after_first_update

torch.set_num_threads(1)


def tiny_run(ppo: PPOConfig, episodes: int) -> Any:
    """A run of two-episode updates on a pool of two tables, evaluated after every update."""
    from deconflict.rl.train import TrainConfig

    return TrainConfig(
        capacity=None,
        episodes=episodes,
        episodes_per_update=2,
        pool_size=2,
        eval_every=1,
        eval_episodes=1,
        heldout_episodes=0,
        pipeline=False,
        ppo=ppo,
    )


def hand_batch(**fields: torch.Tensor) -> Batch:
    n = 4
    base = {
        "own": torch.zeros(n, 3),
        "intruders": torch.zeros(n, 2, 2),
        "mask": torch.zeros(n, 2, dtype=torch.bool),
        "actions": torch.tensor([0, 1, 1, 2]),
        "logprobs": torch.zeros(n),
        "advantages": torch.tensor([1.0, -1.0, 3.0, 1.0]),
        "returns": torch.tensor([1.0, 2.0, 3.0, 4.0]),
        "values": torch.tensor([1.0, 2.0, 3.0, 3.0]),
    }
    return Batch(**{**base, **fields})


def test_batch_diagnostics_on_a_hand_built_batch():
    got = batch_diagnostics(hand_batch())
    # Var[R] = 5/3 and Var[R − V] = Var[0, 0, 0, 1] = 1/4 (unbiased): EV = 1 − 0.15 = 0.85
    assert got["explained_variance"] == pytest.approx(0.85)
    assert got["adv_mean"] == pytest.approx(1.0)
    assert got["adv_std"] == pytest.approx(math.sqrt(8 / 3))
    assert (got["action_slow"], got["action_hold"], got["action_fast"]) == (0.25, 0.5, 0.25)
    flat = batch_diagnostics(hand_batch(returns=torch.ones(4)))
    assert math.isnan(flat["explained_variance"])  # constant returns explain nothing


def net_and_batch(offset: torch.Tensor, **fields: torch.Tensor) -> tuple[Any, Batch]:
    """A network and a batch whose stored log-probabilities are the network's plus
    ``offset``, so the first minibatch's log ratio is exactly −offset."""
    torch.manual_seed(0)
    net = AttentionActorCritic(NetworkConfig(own_features=3, intruder_features=2, width=8))
    batch = hand_batch(own=torch.randn(4, 3), **fields)
    with torch.no_grad():
        logits, _ = net(batch.own, batch.intruders, batch.mask)
        logp = torch.log_softmax(logits, -1).gather(1, batch.actions[:, None]).squeeze(1)
    return net, hand_batch(own=batch.own, logprobs=logp + offset, **fields)


def one_step(net: Any, batch: Batch, **cfg: Any) -> dict[str, float]:
    opt = torch.optim.SGD(net.parameters(), lr=0.0)  # nothing moves: the stats are exact
    options = {"minibatch_size": 4, "update_epochs": 1, "target_kl": None, **cfg}
    return ppo_update(net, opt, batch, PPOConfig(**options), torch.Generator().manual_seed(0))


def test_approx_kl_and_clip_fraction_are_computed_on_the_ratio():
    offset = torch.tensor([0.0, 0.0, 0.5, 0.5])  # ratio 1, 1, e^-0.5, e^-0.5
    net, batch = net_and_batch(offset)
    stats = one_step(net, batch)
    kl = 0.5 * ((math.exp(-0.5) - 1) + 0.5)  # mean of (r − 1) − log r
    assert stats["approx_kl"] == pytest.approx(kl, rel=1e-5)
    assert stats["clip_frac"] == pytest.approx(0.5)  # |e^-0.5 − 1| = 0.39 > 0.2
    assert stats["epochs"] == 1


def test_target_kl_stops_the_epochs_once_the_kl_passes_it():
    net, batch = net_and_batch(torch.full((4,), 0.5))  # approximate KL 0.107 from the start
    assert one_step(net, batch, update_epochs=4, target_kl=0.02)["epochs"] == 1
    assert one_step(net, batch, update_epochs=4, target_kl=0.5)["epochs"] == 4
    assert one_step(net, batch, update_epochs=4, target_kl=None)["epochs"] == 4


def test_clipped_value_loss_is_the_larger_of_the_two_errors():
    net, batch = net_and_batch(torch.zeros(4))
    with torch.no_grad():
        _, v = net(batch.own, batch.intruders, batch.mask)
    # old values 1 below the new ones, returns 1 above: unclipped error 1, clipped 1.8
    _, moved = net_and_batch(torch.zeros(4), values=v - 1, returns=v + 1)
    assert one_step(net, moved)["value_loss"] == pytest.approx(0.5, rel=1e-5)
    assert one_step(net, moved, clip_vloss=True)["value_loss"] == pytest.approx(
        0.5 * 1.8**2, rel=1e-5
    )


def test_advantage_normalisation_gives_mean_0_and_std_1():
    adv = normalize_advantages(torch.tensor([1.0, -1.0, 3.0, 1.0, 10.0]))
    assert float(adv.mean()) == pytest.approx(0.0, abs=1e-6)
    assert float(adv.std()) == pytest.approx(1.0, abs=1e-6)
    one = torch.tensor([2.5])
    assert torch.equal(normalize_advantages(one), one)


def test_entropy_schedule_falls_linearly_to_its_final_value():
    cfg = PPOConfig(ent_coef=0.01, ent_coef_final=0.0)
    assert [entropy_coef(cfg, u, 5) for u in range(5)] == pytest.approx(
        [0.01, 0.0075, 0.005, 0.0025, 0.0]
    )
    assert entropy_coef(PPOConfig(ent_coef=0.01), 3, 5) == 0.01
    with pytest.raises(InputError, match="ent_coef_final"):
        PPOConfig(ent_coef_final=-1.0)


def test_running_moments_match_the_pooled_ones():
    rng = np.random.default_rng(0)
    chunks = [rng.normal(3, 2, size) for size in (5, 17, 1, 40)]
    rms = RunningMeanStd()
    for c in chunks:
        rms.update(c)
    pooled = np.concatenate(chunks)
    assert rms.count == pooled.size
    assert rms.mean == pytest.approx(pooled.mean())
    assert rms.var == pytest.approx(pooled.var())


def test_reward_scaling_divides_by_the_std_of_the_discounted_return():
    rewards = np.array([[1.0, 2.0], [1.0, 0.0], [1.0, 0.0]])
    dones = np.array([[0, 1], [1, 0], [0, 0]], dtype=float)
    valid = np.ones_like(rewards, dtype=bool)
    # column 0: 1, 1 + 0.5·1 = 1.5, then a new trajectory: 1; column 1: 2, then 0, 0
    got = discounted_returns(rewards, dones, gamma=0.5)
    np.testing.assert_allclose(got, [[1.0, 2.0], [1.5, 0.0], [1.0, 0.0]])
    rms = RunningMeanStd()
    scaled, sigma = scale_rewards(rewards, dones, valid, 0.5, rms)
    assert sigma == pytest.approx(np.sqrt(got.var() + 1e-8))
    np.testing.assert_allclose(scaled, rewards / sigma)
    assert rms.count == 6


def test_value_warmup_moves_only_the_value_head_and_leaves_the_optimiser_alone_elsewhere():
    net, batch = net_and_batch(torch.zeros(4))
    before = {k: v.clone() for k, v in net.state_dict().items()}
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    cfg = PPOConfig(minibatch_size=4, update_epochs=3, target_kl=None)
    ppo_update(net, opt, batch, cfg, torch.Generator().manual_seed(0), value_only=True)
    after = net.state_dict()
    moved = {k for k in before if not torch.equal(before[k], after[k])}
    assert moved == {"value_head.weight", "value_head.bias"}
    assert all(p.requires_grad for p in net.parameters())  # unfrozen again
    touched = {id(p) for p in opt.state}
    assert touched == {id(net.value_head.weight), id(net.value_head.bias)}
    ppo_update(net, opt, batch, cfg, torch.Generator().manual_seed(0))  # then everything learns
    assert not torch.equal(before["policy_head.weight"], net.state_dict()["policy_head.weight"])


def test_value_warmup_is_a_range_checked_option_that_old_configs_do_not_show():
    from deconflict.rl.train_config import TrainConfig

    with pytest.raises(InputError, match="value_warmup"):
        PPOConfig(value_warmup=-1)
    assert "value_warmup" not in TrainConfig().to_json()["ppo"]
    cfg = TrainConfig(ppo=PPOConfig(value_warmup=5))
    assert TrainConfig.from_json(cfg.to_json()) == cfg


def _critic_net(separate: bool) -> tuple[AttentionActorCritic, Batch]:
    torch.manual_seed(0)
    config = NetworkConfig(own_features=3, intruder_features=2, width=8, separate_critic=separate)
    mask = torch.tensor([[True, False], [True, True], [False, False], [False, True]])
    batch = hand_batch(own=torch.randn(4, 3), intruders=torch.randn(4, 2, 2), mask=mask)
    return AttentionActorCritic(config), batch


def test_a_separate_critic_keeps_value_gradients_out_of_the_policy_encoder():
    shared, batch = _critic_net(separate=False)
    net, _ = _critic_net(separate=True)
    # The shared network is the one every model file before the option holds: same keys.
    policy_keys = set(shared.state_dict())
    assert policy_keys < set(net.state_dict())
    assert {k for k in net.state_dict() if k not in policy_keys} == {
        f"critic.{k}" for k in shared.state_dict() if not k.startswith(("policy_", "value_"))
    }
    for model in (shared, net):
        logits, _ = model(batch.own, batch.intruders, batch.mask)
        assert torch.equal(model.logits(batch.own, batch.intruders, batch.mask), logits)
    _, value = net(batch.own, batch.intruders, batch.mask)
    value.sum().backward()
    grads = {name: p.grad for name, p in net.named_parameters()}
    assert all(grads[k] is None for k in policy_keys if not k.startswith("value_head."))
    assert all(grads[k] is not None for k in grads if k.startswith("critic."))
    assert float(grads["critic.own_embed.weight"].abs().sum()) > 0
    shared_value = shared(batch.own, batch.intruders, batch.mask)[1]
    shared_value.sum().backward()  # the shared encoder, by contrast, takes the value's gradient
    assert shared.own_embed.weight.grad is not None
    assert shared.own_embed.weight.grad.abs().sum() > 0


def test_value_warmup_with_a_separate_critic_moves_only_the_critic():
    net, batch = _critic_net(separate=True)
    before = {k: v.clone() for k, v in net.state_dict().items()}
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    cfg = PPOConfig(minibatch_size=4, update_epochs=3, target_kl=None)
    ppo_update(net, opt, batch, cfg, torch.Generator().manual_seed(0), value_only=True)
    moved = {k for k, v in net.state_dict().items() if not torch.equal(before[k], v)}
    assert moved and all(k.startswith(("critic.", "value_head.")) for k in moved)
    assert "critic.own_embed.weight" in moved


def test_separate_critic_is_a_ppo_option_that_round_trips_and_old_configs_do_not_show():
    from deconflict.rl.train_config import TrainConfig

    assert "separate_critic" not in TrainConfig().to_json()["ppo"]
    cfg = TrainConfig(ppo=PPOConfig(separate_critic=True))
    assert cfg.to_json()["ppo"]["separate_critic"] is True
    assert TrainConfig.from_json(cfg.to_json()) == cfg


def test_update_ema_moves_each_weight_by_one_minus_the_decay():
    from deconflict.rl.ppo import update_ema

    net, _ = _critic_net(separate=False)
    ema, _ = _critic_net(separate=False)
    with torch.no_grad():
        for p in ema.parameters():
            p.add_(1.0)  # every averaged weight one above the trained one
    before = {k: v.clone() for k, v in ema.state_dict().items()}
    update_ema(ema, net, 0.9)
    for k, v in ema.state_dict().items():
        assert torch.allclose(v, 0.9 * before[k] + 0.1 * net.state_dict()[k]), k
        assert torch.allclose(v - net.state_dict()[k], torch.full_like(v, 0.9)), k
    update_ema(ema, net, 0.0)  # decay 0: the average is the weights
    assert all(torch.equal(v, net.state_dict()[k]) for k, v in ema.state_dict().items())


def test_ema_decay_is_a_range_checked_option_that_old_configs_do_not_show():
    from deconflict.cli.train_parse import parse_overrides
    from deconflict.rl.train_config import TrainConfig

    for bad in (-0.1, 1.0):
        with pytest.raises(InputError, match="ema_decay"):
            PPOConfig(ema_decay=bad)
    assert parse_overrides(PPOConfig, ["ema_decay=0.9"], "--ppo") == {"ema_decay": 0.9}
    assert "ema_decay" not in TrainConfig().to_json()["ppo"]
    cfg = TrainConfig(ppo=PPOConfig(ema_decay=0.9))
    assert cfg.to_json()["ppo"]["ema_decay"] == 0.9
    assert TrainConfig.from_json(cfg.to_json()) == cfg


def test_with_ema_selection_flies_and_best_pt_keeps_the_average_and_a_resume_restores_it(
    tmp_path,
):
    from deconflict.rl.model import load_model
    from deconflict.rl.train import Trainer

    cfg = tiny_run(PPOConfig(ema_decay=0.5, learning_rate=1e-2), episodes=6)
    (tmp_path / "a").mkdir()
    straight = Trainer(cfg, tmp_path / "a")
    seen: list[tuple[float, dict[str, torch.Tensor]]] = []

    def record(row: dict[str, Any]) -> None:
        assert straight.ema is not None
        seen.append(
            (row["eval_score"], {k: v.clone() for k, v in straight.ema.state_dict().items()})
        )

    straight.train(record)
    assert straight.ema is not None and straight.selected is straight.ema
    trained, average = straight.net.state_dict(), straight.ema.state_dict()
    assert any(not torch.equal(trained[k], average[k]) for k in trained)  # they differ
    best = min(range(len(seen)), key=lambda i: seen[i][0])  # first of the lowest, as kept
    kept, _, _ = load_model(tmp_path / "a" / "best.pt")
    assert all(torch.equal(kept.state_dict()[k], v) for k, v in seen[best][1].items())
    last, _, _ = load_model(tmp_path / "a" / "last.pt")  # last.pt: the trained weights
    assert all(torch.equal(last.state_dict()[k], v) for k, v in trained.items())

    _, rest = resumed_after_first_update(cfg, tmp_path / "b")
    rest.train()
    assert rest.ema is not None
    assert all(torch.equal(rest.ema.state_dict()[k], v) for k, v in average.items())
    assert (tmp_path / "a" / "log.csv").read_bytes() == (tmp_path / "b" / "log.csv").read_bytes()


def test_the_kl_target_falls_log_linearly_and_the_step_factor_follows_the_measured_kl():
    assert kl_target(PPOConfig(), 5, 10) is None  # off by default
    assert kl_target(PPOConfig(kl_adapt=1e-3), 7, 10) == 1e-3
    cfg = PPOConfig(kl_adapt=1e-3, kl_adapt_final=1e-5)
    assert kl_target(cfg, 0, 11) == pytest.approx(1e-3)
    assert kl_target(cfg, 5, 11) == pytest.approx(1e-4)  # half-way in log
    assert kl_target(cfg, 10, 11) == pytest.approx(1e-5)
    assert adapt_lr_scale(0.5, 2.1e-3, 1e-3) == pytest.approx(0.5 / 1.5)
    assert adapt_lr_scale(0.5, 2.0e-3, 1e-3) == 0.5  # within [target / 2, 2 target]: kept
    assert adapt_lr_scale(0.5, 0.5e-3, 1e-3) == 0.5
    assert adapt_lr_scale(0.5, 0.4e-3, 1e-3) == pytest.approx(0.75)
    assert adapt_lr_scale(0.9, 0.0, 1e-3) == 1.0  # never above the base step size
    assert step_size(PPOConfig(learning_rate=1e-4), 5, 10, 0.5) == pytest.approx(5e-5)
    annealed = PPOConfig(learning_rate=1e-4, anneal_lr=True)
    assert step_size(annealed, 5, 10, 0.5) == pytest.approx(2.5e-5)


def test_kl_adapt_is_range_checked_needs_its_start_and_old_configs_do_not_show_it():
    from deconflict.cli.train_parse import parse_overrides
    from deconflict.rl.train_config import TrainConfig

    for bad in (0.0, -1e-3, 11.0):
        with pytest.raises(InputError, match="kl_adapt"):
            PPOConfig(kl_adapt=bad)
    with pytest.raises(InputError, match="set kl_adapt too"):
        PPOConfig(kl_adapt_final=1e-5)
    assert parse_overrides(PPOConfig, ["kl_adapt=1e-3"], "--ppo") == {"kl_adapt": 1e-3}
    assert not {"kl_adapt", "kl_adapt_final"} & TrainConfig().to_json()["ppo"].keys()
    cfg = TrainConfig(ppo=PPOConfig(kl_adapt=1e-3, kl_adapt_final=1e-5))
    assert cfg.to_json()["ppo"]["kl_adapt_final"] == 1e-5
    assert TrainConfig.from_json(cfg.to_json()) == cfg


def test_with_kl_adapt_each_update_steps_at_its_logged_rate_and_a_resume_is_exact(tmp_path):
    from deconflict.rl.train import Trainer

    # a target far under what a step of 1e-2 gives: the factor must fall every update
    ppo = PPOConfig(learning_rate=1e-2, anneal_lr=True, kl_adapt=1e-9, kl_adapt_final=1e-10)
    cfg = tiny_run(ppo, episodes=8)
    (tmp_path / "a").mkdir()
    straight = Trainer(cfg, tmp_path / "a")
    rows: list[dict[str, Any]] = []
    straight.train(rows.append)
    scale = 1.0
    for row in rows:
        u = row["update"]
        assert row["kl_target"] == pytest.approx(kl_target(cfg.ppo, u, cfg.updates))
        assert row["lr_scale"] == pytest.approx(scale)
        assert row["learning_rate"] == pytest.approx(1e-2 * scale * (1 - u / cfg.updates))
        scale = adapt_lr_scale(scale, row["approx_kl"], row["kl_target"])
    assert rows[-1]["lr_scale"] < 1.0 and straight.lr_scale == pytest.approx(scale)
    _, rest = resumed_after_first_update(cfg, tmp_path / "b")
    rest.train()
    assert rest.lr_scale == straight.lr_scale
    assert (tmp_path / "a" / "log.csv").read_bytes() == (tmp_path / "b" / "log.csv").read_bytes()


def test_the_annealed_clip_range_falls_linearly_and_each_update_uses_it(tmp_path, monkeypatch):
    import deconflict.rl.train as train_module
    from deconflict.rl.train import Trainer
    from deconflict.rl.train_config import TrainConfig

    assert clip_range(PPOConfig(), 3, 4) == 0.2
    cfg = PPOConfig(anneal_clip=True, clip_coef=0.2)
    assert [clip_range(cfg, u, 4) for u in range(4)] == pytest.approx([0.2, 0.15, 0.1, 0.05])
    assert "anneal_clip" not in TrainConfig().to_json()["ppo"]
    run = tiny_run(PPOConfig(anneal_clip=True, learning_rate=1e-2), episodes=8)
    assert TrainConfig.from_json(run.to_json()) == run
    seen: list[float] = []
    real = train_module.ppo_update

    def spy(net, optimizer, batch, step_cfg, *rest):  # type: ignore[no-untyped-def]
        seen.append(step_cfg.clip_coef)
        return real(net, optimizer, batch, step_cfg, *rest)

    (tmp_path / "a").mkdir()
    trainer = Trainer(run, tmp_path / "a")
    rows: list[dict[str, Any]] = []
    monkeypatch.setattr(train_module, "ppo_update", spy)
    trainer.train(rows.append)
    assert seen == pytest.approx([0.2, 0.15, 0.1, 0.05])
    assert [r["clip_coef"] for r in rows] == pytest.approx(seen)

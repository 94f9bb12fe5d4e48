"""GAE on a hand-computed case, the attention mask, and the reward terms."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from deconflict.rl.network import AttentionActorCritic, NetworkConfig
from deconflict.rl.ppo import compute_gae
from deconflict.rl.rewards import REWARD_TERMS, RewardWeights, reward_terms, speed_ratio

torch.set_num_threads(1)


def test_gae_hand_computed():
    rewards = np.array([[1.0, 0.0], [0.0, 0.0], [2.0, 0.0]])
    values = np.array([[0.5, 0.0], [0.2, 0.0], [0.1, 0.0]])
    dones = np.array([[0, 0], [0, 0], [1, 0]], dtype=float)
    next_values = np.array([9.0, 1.0])  # column 0 ended: its bootstrap value is ignored
    adv, ret = compute_gae(rewards, values, dones, next_values, gamma=0.9, lam=0.8)
    # column 0: δ2 = 2 − 0.1; δ1 = 0.9·0.1 − 0.2; δ0 = 1 + 0.9·0.2 − 0.5; A_t = δ_t + 0.72 A_{t+1}
    np.testing.assert_allclose(adv[:, 0], [0.68 + 0.72 * 1.258, 1.258, 1.9])
    # column 1 bootstraps from V = 1: δ2 = 0.9
    np.testing.assert_allclose(adv[:, 1], [0.72**2 * 0.9, 0.72 * 0.9, 0.9])
    np.testing.assert_allclose(ret, adv + values)


def test_absent_intruders_never_change_the_output():
    torch.manual_seed(0)
    net = AttentionActorCritic(NetworkConfig(own_features=4, intruder_features=5, width=16))
    own = torch.randn(6, 4)
    intr = torch.randn(6, 3, 5)
    mask = torch.tensor([[1, 1, 0], [1, 0, 0], [0, 0, 0], [1, 1, 1], [0, 1, 0], [1, 0, 1]]).bool()
    logits, value = net(own, intr, mask)
    scrambled = torch.where(mask[..., None], intr, torch.randn_like(intr) * 100)
    logits2, value2 = net(own, scrambled, mask)
    torch.testing.assert_close(logits, logits2)
    torch.testing.assert_close(value, value2)
    assert torch.isfinite(logits).all()  # a row with no intruder at all is fine


def dense_reference(net, own, intr, mask):
    """The attention written out over every slot (masked softmax, then a weighted sum)."""
    e_own = torch.relu(net.own_embed(own))
    e_int = torch.relu(net.intruder_embed(intr))
    scores = (e_int * net.query(e_own)[:, None, :]).sum(-1) / e_own.shape[-1] ** 0.5
    weights = torch.softmax(scores.masked_fill(~mask, float("-inf")), dim=-1)
    weights = torch.where(mask, weights, torch.zeros_like(weights))
    context = (weights[..., None] * e_int).sum(1)
    hidden = net.trunk(torch.cat([context, e_own], dim=-1))
    return net.policy_head(hidden), net.value_head(hidden).squeeze(-1)


def test_packed_attention_equals_the_dense_formula_and_its_gradients_are_finite():
    torch.manual_seed(1)
    net = AttentionActorCritic(NetworkConfig(own_features=4, intruder_features=5, width=16))
    own, intr = torch.randn(7, 4), torch.randn(7, 3, 5)
    mask = torch.tensor(
        [[1, 1, 0], [1, 0, 0], [0, 0, 0], [1, 1, 1], [0, 1, 0], [1, 0, 1], [0, 0, 0]]
    ).bool()
    logits, value = net(own, intr, mask)
    ref_logits, ref_value = dense_reference(net, own, intr, mask)
    torch.testing.assert_close(logits, ref_logits)
    torch.testing.assert_close(value, ref_value)
    (logits.square().sum() + value.sum()).backward()
    grads = {name: p.grad.clone() for name, p in net.named_parameters()}
    assert all(torch.isfinite(g).all() for g in grads.values())
    net.zero_grad()
    ref_logits, ref_value = dense_reference(net, own, intr, mask)
    (ref_logits.square().sum() + ref_value.sum()).backward()
    for name, p in net.named_parameters():
        torch.testing.assert_close(grads[name], p.grad, msg=name)
    no_one = net(own[:2], intr[:2], torch.zeros(2, 3, dtype=torch.bool))  # no intruder anywhere
    assert all(torch.isfinite(t).all() for t in no_one)


def test_present_intruder_does_change_the_output():
    torch.manual_seed(0)
    net = AttentionActorCritic(NetworkConfig(own_features=4, intruder_features=5, width=16))
    own, intr = torch.randn(1, 4), torch.randn(1, 2, 5)
    mask = torch.tensor([[True, False]])
    _, v1 = net(own, intr, mask)
    _, v2 = net(own, intr, torch.tensor([[True, True]]))
    assert not torch.allclose(v1, v2)


def test_reward_terms_on_hand_built_states():
    w = RewardWeights(alpha=0.1, step_penalty=0.005, action_penalty=0.01, max_time_factor=3.0)
    nearest = np.array([100.0, 150.0, 325.0, 500.0, 800.0, np.inf])
    changed = np.array([True, False, False, True, False, False])
    over = np.array([False, False, False, False, False, True])
    terms = reward_terms(nearest, changed, over, w)
    np.testing.assert_allclose(terms["safety_nmac"], [-1, 0, 0, 0, 0, 0])
    # −α + δ·d with δ = α / 500: at 150 m −0.07, at 325 m −0.035, at 500 m 0 (continuous)
    np.testing.assert_allclose(terms["safety_lowc"], [0, -0.07, -0.035, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(terms["time_step"], [-0.005] * 5 + [0])
    np.testing.assert_allclose(terms["time_over"], [0] * 5 + [-1])
    np.testing.assert_allclose(terms["action"], [-0.01, 0, 0, -0.01, 0, 0])
    assert w.delta == pytest.approx(0.1 / 500)


def test_delay_term_is_paid_while_slower_than_cruise_and_off_for_the_paper_reward():
    nearest = np.full(4, np.inf)
    no = np.zeros(4, dtype=bool)
    ratio = np.array([1.0, 0.5, 1.2, np.nan])  # cruise, half speed, faster, unknown
    paper = reward_terms(nearest, no, no, RewardWeights(delay_penalty=0.0), ratio)
    np.testing.assert_array_equal(paper["time_delay"], 0.0)
    terms = reward_terms(nearest, no, no, RewardWeights(delay_penalty=0.2), ratio)
    np.testing.assert_allclose(terms["time_delay"], [0.0, -0.1, 0.0, 0.0])
    assert set(terms) == set(REWARD_TERMS)
    from types import SimpleNamespace

    from deconflict.sim.state import AIRBORNE, ARRIVED

    state = SimpleNamespace(  # flying at half cruise, arrived, padding slot
        speed_mps=np.array([[10.0, 5.0, 0.0]]),
        cruise_mps=np.array([[20.0, 20.0, 0.0]]),
        status=np.array([[AIRBORNE, ARRIVED, AIRBORNE]]),
    )
    np.testing.assert_allclose(speed_ratio(state), [[0.5, 1.0, 1.0]])

"""Proximal policy optimisation for a shared multi-agent policy, CleanRL-style but importable.

Phases, as in CleanRL's ``ppo.py``: *rollout* (in :mod:`deconflict.rl.train`), *GAE*
(:func:`compute_gae`), *update* (:func:`ppo_update`), *log* (the returned stats and
:func:`batch_diagnostics`: what a collapse looks like). Every agent-decision is one sample;
agents of all episodes share the network. The standard remedies are options of
:class:`PPOConfig`: a KL target, advantage normalisation, value-loss clipping, reward
scaling (:func:`scale_rewards`), an entropy schedule (:func:`entropy_coef`), an annealed
clip range (:func:`clip_range`) and an adaptive step size (:func:`kl_target`,
:func:`adapt_lr_scale`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from deconflict.checks import Range
from deconflict.errors import InputError
from deconflict.rl.network import AttentionActorCritic

PPO_RANGES: dict[str, Range] = {
    "learning_rate": Range(0, 1, lo_open=True),
    "gamma": Range(0, 1),
    "gae_lambda": Range(0, 1),
    "clip_coef": Range(0, 10, lo_open=True),
    "ent_coef": Range(0, 10),
    "vf_coef": Range(0, 100),
    "update_epochs": Range(1, 1000),
    "minibatch_size": Range(1, 10_000_000),
    "max_grad_norm": Range(0, 1e6, lo_open=True),
    "target_kl": Range(0, 10, lo_open=True),
    "ent_coef_final": Range(0, 10),
    "value_warmup": Range(0, 1_000_000),
    "ema_decay": Range(0, 1, hi_open=True),
    "kl_adapt": Range(0, 10, lo_open=True),
    "kl_adapt_final": Range(0, 10, lo_open=True),
}
"""Allowed value of each numeric :class:`PPOConfig` field (``target_kl``,
``ent_coef_final``, ``kl_adapt`` and ``kl_adapt_final`` may also be None)."""

KL_ADAPT_FACTOR = 1.5
"""Step of the adaptive step size: divided by this after an update whose approximate KL passed
twice its target, multiplied by it (up to 1) after one that stayed under half of it."""

ACTION_NAMES = ("slow", "hold", "fast")
"""Log names of the actions {−Δv, hold, +Δv}, in action-index order."""


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyper-parameters.

    Defaults follow the public anchors of the D2MAV-A lineage (lr 1e-4, clip 0.2,
    entropy 1e-4, γ = λ = 0.95) except epochs (8 → 4) and minibatch (512 → 2048),
    which keep an update within a CPU budget at about 50,000 samples per update.
    """

    learning_rate: float = 1e-4
    """Adam step size."""
    anneal_lr: bool = False
    """Decay the step size linearly to 0 over the run (CleanRL's default), so a good policy
    found late is refined rather than drifted away from."""
    gamma: float = 0.95
    """Discount per decision step."""
    gae_lambda: float = 0.95
    """GAE λ."""
    clip_coef: float = 0.2
    """Policy-ratio clip ε."""
    ent_coef: float = 3e-3
    """Entropy bonus weight (1e-4 in the lineage collapses to never slowing down here)."""
    vf_coef: float = 0.5
    """Value-loss weight."""
    update_epochs: int = 4
    """Passes over each rollout."""
    minibatch_size: int = 2048
    """Samples per gradient step."""
    max_grad_norm: float = 0.5
    """Gradient clipping norm."""
    norm_adv: bool = True
    """Normalise advantages per minibatch."""
    target_kl: float | None = 0.02
    """Stop an update's epochs early once the approximate KL passes this (None = never)."""
    clip_vloss: bool = False
    """Clip the value loss as the policy ratio is clipped: the new value may move at most
    ``clip_coef`` from the value that flew the rollout (CleanRL's ``clip_vloss``)."""
    norm_reward: bool = False
    """Divide every reward by the running standard deviation of the discounted return
    (gym's ``NormalizeReward``), so the value targets keep one scale as the policy changes."""
    ent_coef_final: float | None = None
    """Entropy weight of the last update: the weight falls linearly from ``ent_coef`` at
    update 0 (None = constant ``ent_coef``). On the 20,000-episode mixture recipe, falling to
    3e-4 hardly sharpened the late policy (0.45 nats against 0.51) and did not stop its late
    changes (``PREREGISTERED-entropy.md``; ``docs/commands/train.md``)."""
    value_warmup: int = 0
    """Updates at the start of a run that fit only the value head (and the value's encoder
    with ``separate_critic``), leaving the policy and the layers it shares with the value as
    they are: a warm start's critic first learns the returns of its new conditions, so that the
    first policy steps follow calibrated advantages."""
    separate_critic: bool = False
    """Give the value an encoder of its own (:class:`~deconflict.rl.network.NetworkConfig`),
    so that fitting the returns never moves the features the policy reads. On the shipped
    command (5 seeds) it removes the queue episode, which that gradient drives, but the policy's
    features then learn C = 7 safety more slowly; ``vf_coef=0.1`` removes the episode and keeps
    C = 7 (``docs/commands/train.md``)."""
    ema_decay: float = 0.0
    """Selection flies an exponential moving average of the weights instead of the weights
    themselves: after every update ``ema ← decay · ema + (1 − decay) · weights`` (0 = off).
    ``best.pt`` and ``--keep-evaluated`` keep the average; rollouts, ``last.pt`` and the
    checkpoint's network are the trained weights. Tested on 5 seeds of the capped command
    against the swings of the selection evaluations: 0.9 (about 10 updates) leaves them as they
    were, and 0.98 (about 50) steadies them but picks policies less safe held out. On the
    20,000-episode mixture recipe 0.98 removes the late rises on fresh tables, but the average
    lags the trained weights and the policies it picks are less safe (``PREREGISTERED-ema20k.md``;
    ``docs/commands/train.md``)."""

    anneal_clip: bool = False
    """Decay the clip range linearly to 0 over the run, as ``anneal_lr`` decays the step size
    (the PPO paper's Atari recipe, ε = 0.1 × α). Above a few per cent of its starting value an
    update's KL hardly depends on the step size, so annealing the step size alone leaves the
    updates as large until the last twentieth of a run. On the 20,000-episode mixture recipe
    (seeds 0 and 2) it keeps the no-collapse rule on the own and on fresh tables, but the policy
    stops improving at 3–4× the raw runs' NMAC/fh (``PREREGISTERED-clip.md``;
    ``docs/commands/train.md``)."""
    kl_adapt: float | None = None
    """Adaptive step size: the approximate KL that an update should reach at update 0. After
    each update the step size's factor (at most 1, so the step is never above
    ``learning_rate``, annealed with ``anneal_lr``) is divided by :data:`KL_ADAPT_FACTOR` when
    the update's approximate KL passed twice the target, and multiplied by it when the KL stayed
    under half of it (None = off). On the 20,000-episode mixture recipe, a target falling from
    1.5e-3 to 1.5e-5 cut the factor to 0.04 by a quarter of the run and the policy stopped
    learning at 30–58 NMAC/fh: above a few per cent of its starting value, an update's KL hardly
    depends on the step size (``PREREGISTERED-kl.md``; ``docs/commands/train.md``)."""
    kl_adapt_final: float | None = None
    """The ``kl_adapt`` target of the last update: the target falls log-linearly from
    ``kl_adapt`` at update 0 (None = constant ``kl_adapt``)."""

    def __post_init__(self) -> None:
        for name, allowed in PPO_RANGES.items():
            allowed.check(f"--ppo {name}", getattr(self, name))
        if self.kl_adapt_final is not None and self.kl_adapt is None:
            raise InputError(
                "--ppo kl_adapt_final is the end of the kl_adapt schedule: set kl_adapt too"
            )


def entropy_coef(cfg: PPOConfig, update: int, updates: int) -> float:
    """Entropy weight of update ``update`` of ``updates``: ``ent_coef``, or the linear
    schedule to ``ent_coef_final`` (a function of the update number only, so resume is exact)."""
    if cfg.ent_coef_final is None:
        return cfg.ent_coef
    return cfg.ent_coef + (cfg.ent_coef_final - cfg.ent_coef) * update / max(updates - 1, 1)


def step_size(cfg: PPOConfig, update: int, updates: int, scale: float = 1.0) -> float:
    """Adam step size of update ``update`` of ``updates``: ``learning_rate`` times ``scale``
    (``kl_adapt``'s factor), times ``1 − update / updates`` with ``anneal_lr``."""
    lr = cfg.learning_rate * scale
    if cfg.anneal_lr:
        lr *= 1.0 - update / updates
    return lr


def clip_range(cfg: PPOConfig, update: int, updates: int) -> float:
    """Clip range of update ``update`` of ``updates``: ``clip_coef``, or with ``anneal_clip``
    ``clip_coef · (1 − update / updates)`` (a function of the update number only)."""
    if not cfg.anneal_clip:
        return cfg.clip_coef
    return cfg.clip_coef * (1.0 - update / updates)


def kl_target(cfg: PPOConfig, update: int, updates: int) -> float | None:
    """Approximate-KL target of update ``update`` of ``updates`` with ``kl_adapt`` (None when
    off): ``kl_adapt``, or its log-linear schedule to ``kl_adapt_final``."""
    if cfg.kl_adapt is None:
        return None
    if cfg.kl_adapt_final is None:
        return cfg.kl_adapt
    frac = update / max(updates - 1, 1)
    return float(cfg.kl_adapt * (cfg.kl_adapt_final / cfg.kl_adapt) ** frac)


def adapt_lr_scale(scale: float, approx_kl: float, target: float) -> float:
    """The step-size factor after an update whose approximate KL was ``approx_kl`` against
    ``target``: smaller by :data:`KL_ADAPT_FACTOR` above twice the target, larger by it (at most
    1) under half of it, else unchanged."""
    if approx_kl > 2.0 * target:
        return scale / KL_ADAPT_FACTOR
    if approx_kl < 0.5 * target:
        return min(1.0, scale * KL_ADAPT_FACTOR)
    return scale


@dataclass
class RunningMeanStd:
    """Running mean and variance of a stream of numbers (Chan et al.'s parallel update)."""

    count: float = 0.0
    mean: float = 0.0
    var: float = 1.0

    def update(self, x: np.ndarray) -> None:
        """Fold the values ``x`` (any shape) into the running moments."""
        n = float(x.size)
        if n == 0:
            return
        b_mean, b_var = float(x.mean()), float(x.var())
        total = self.count + n
        delta = b_mean - self.mean
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        self.mean, self.var, self.count = self.mean + delta * n / total, m2 / total, total


def discounted_returns(rewards: np.ndarray, dones: np.ndarray, gamma: float) -> np.ndarray:
    """Running discounted return of every slot, forward in time, restarting after a done:
    G_t = r_t + γ · G_{t−1} · (1 − done_{t−1}); (T, m) like ``rewards``."""
    out = np.zeros_like(rewards, dtype=np.float64)
    acc = np.zeros(rewards.shape[1])
    for t in range(rewards.shape[0]):
        acc = rewards[t] + gamma * acc
        out[t] = acc
        acc = acc * (1.0 - dones[t])
    return out


def scale_rewards(
    rewards: np.ndarray, dones: np.ndarray, valid: np.ndarray, gamma: float, rms: RunningMeanStd
) -> tuple[np.ndarray, float]:
    """(rewards ÷ σ, σ): σ the running standard deviation of the discounted return, after
    folding in this rollout's returns (its valid samples) into ``rms``."""
    rms.update(discounted_returns(rewards, dones, gamma)[valid])
    sigma = float(np.sqrt(rms.var + 1e-8))
    return rewards / sigma, sigma


def normalize_advantages(adv: torch.Tensor) -> torch.Tensor:
    """Advantages shifted and scaled to mean 0, standard deviation 1 (unchanged if one)."""
    if adv.numel() <= 1:
        return adv
    return (adv - adv.mean()) / (adv.std() + 1e-8)


def compute_gae(
    rewards: np.ndarray,
    values: np.ndarray,
    dones: np.ndarray,
    next_values: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimates for independent agent trajectories.

    Args:
        rewards: r_t, (T, m).
        values: V(s_t), (T, m).
        dones: 1 where the agent's trajectory ends after step t (arrived), (T, m).
        next_values: V(s_{T}) after the last step, for trajectories still running, (m,).
        gamma: discount; lam: GAE λ.

    Returns:
        (advantages, returns), each (T, m).
    """
    steps = rewards.shape[0]
    adv = np.zeros_like(rewards, dtype=np.float64)
    last = np.zeros(rewards.shape[1])
    for t in reversed(range(steps)):
        nxt = next_values if t == steps - 1 else values[t + 1]
        live = 1.0 - dones[t]
        delta = rewards[t] + gamma * nxt * live - values[t]
        last = delta + gamma * lam * live * last
        adv[t] = last
    return adv, adv + values


@dataclass(frozen=True)
class Batch:
    """Flat PPO samples (one row per agent-decision)."""

    own: torch.Tensor
    intruders: torch.Tensor
    mask: torch.Tensor
    actions: torch.Tensor
    logprobs: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    values: torch.Tensor


def batch_diagnostics(batch: Batch, n_actions: int = len(ACTION_NAMES)) -> dict[str, float]:
    """What the rollout looked like before the update: the explained variance of the returns
    by the values that flew it (1 − Var[R − V] / Var[R]; NaN if the returns are constant),
    the raw advantages' mean and standard deviation, and the share of each action taken."""
    ret, val = batch.returns.double(), batch.values.double()
    var_ret = float(ret.var()) if ret.numel() > 1 else 0.0
    explained = 1.0 - float((ret - val).var()) / var_ret if var_ret > 0 else float("nan")
    adv = batch.advantages.double()
    counts = torch.bincount(batch.actions.long(), minlength=n_actions).double()
    share = counts / max(batch.actions.numel(), 1)
    return {
        "explained_variance": explained,
        "adv_mean": float(adv.mean()) if adv.numel() else float("nan"),
        "adv_std": float(adv.std()) if adv.numel() > 1 else float("nan"),
        **{f"action_{name}": float(share[k]) for k, name in enumerate(ACTION_NAMES)},
    }


@torch.no_grad()
def update_ema(ema: torch.nn.Module, net: torch.nn.Module, decay: float) -> None:
    """Move every weight of ``ema`` towards ``net``'s: ``ema ← decay · ema + (1 − decay) · net``
    (``--ppo ema_decay``; the two have the same architecture)."""
    for e, p in zip(ema.state_dict().values(), net.state_dict().values(), strict=True):
        e.lerp_(p, 1.0 - decay)


def ppo_update(
    net: AttentionActorCritic,
    optimizer: torch.optim.Optimizer,
    batch: Batch,
    cfg: PPOConfig,
    generator: torch.Generator,
    ent_coef: float | None = None,
    value_only: bool = False,
) -> dict[str, float]:
    """Clipped-surrogate PPO epochs over ``batch``.

    Args:
        ent_coef: entropy weight of this update (None: ``cfg.ent_coef``).
        value_only: fit only the value's own parameters (``value_warmup``: its head, and its
            encoder with ``separate_critic``): the other parameters get no gradient, so neither
            they nor their optimiser state move.

    Returns:
        Means over the minibatch steps of the policy and value loss, entropy, approximate KL
        ((r − 1) − log r) and clip fraction; ``epochs``, the epochs run (fewer than
        ``update_epochs`` when ``target_kl`` stopped them).
    """
    ent_coef = cfg.ent_coef if ent_coef is None else ent_coef
    stats = {
        "policy_loss": 0.0,
        "value_loss": 0.0,
        "entropy": 0.0,
        "approx_kl": 0.0,
        "clip_frac": 0.0,
    }
    value_names = net.value_parameter_prefixes()
    frozen = [
        p for name, p in net.named_parameters() if value_only and not name.startswith(value_names)
    ]
    for p in frozen:
        p.requires_grad_(False)
    try:
        return _epochs(net, optimizer, batch, cfg, generator, ent_coef, value_only, stats)
    finally:
        for p in frozen:
            p.requires_grad_(True)


def _epochs(
    net: AttentionActorCritic,
    optimizer: torch.optim.Optimizer,
    batch: Batch,
    cfg: PPOConfig,
    generator: torch.Generator,
    ent_coef: float,
    value_only: bool,
    stats: dict[str, float],
) -> dict[str, float]:
    n = batch.actions.shape[0]
    count = epochs = 0
    for _ in range(cfg.update_epochs):
        if cfg.target_kl is not None and count and stats["approx_kl"] / count > cfg.target_kl:
            break
        epochs += 1
        order = torch.randperm(n, generator=generator)
        for start in range(0, n, cfg.minibatch_size):
            mb = order[start : start + cfg.minibatch_size]
            logits, value = net(batch.own[mb], batch.intruders[mb], batch.mask[mb])
            # Categorical log-probabilities and entropy, without the distribution object's
            # argument checks (a tenth of the step's time at this network size).
            logp_all = torch.log_softmax(logits, dim=-1)
            new_logp = logp_all.gather(1, batch.actions[mb].long()[:, None]).squeeze(1)
            entropy = -(logp_all.exp() * logp_all).sum(-1).mean()
            log_ratio = new_logp - batch.logprobs[mb]
            ratio = log_ratio.exp()
            with torch.no_grad():
                approx_kl = ((ratio - 1) - log_ratio).mean()
                clip_frac = ((ratio - 1.0).abs() > cfg.clip_coef).float().mean()
            adv = batch.advantages[mb]
            if cfg.norm_adv:
                adv = normalize_advantages(adv)
            pg_loss = torch.max(
                -adv * ratio, -adv * torch.clamp(ratio, 1 - cfg.clip_coef, 1 + cfg.clip_coef)
            ).mean()
            v_err = (value - batch.returns[mb]) ** 2
            if cfg.clip_vloss:
                old = batch.values[mb]
                v_clipped = old + torch.clamp(value - old, -cfg.clip_coef, cfg.clip_coef)
                v_err = torch.max(v_err, (v_clipped - batch.returns[mb]) ** 2)
            v_loss = 0.5 * v_err.mean()
            if value_only:
                loss = cfg.vf_coef * v_loss
            else:
                loss = pg_loss - ent_coef * entropy + cfg.vf_coef * v_loss
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(net.parameters(), cfg.max_grad_norm)
            optimizer.step()
            for key, val in (
                ("policy_loss", pg_loss),
                ("value_loss", v_loss),
                ("entropy", entropy),
                ("approx_kl", approx_kl),
                ("clip_frac", clip_frac),
            ):
                stats[key] += float(val.detach())
            count += 1
    return {**{k: v / max(count, 1) for k, v in stats.items()}, "epochs": float(epochs)}

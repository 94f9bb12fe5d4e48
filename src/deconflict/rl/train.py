"""Training the shared policy with PPO on DCB-conditioned schedule tables.

One *update*: draw ``episodes_per_update`` tables from the pool (with replacement), fly
them together with the policy sampling actions (:class:`~deconflict.rl.rollout.TrainingHook`),
compute GAE, run PPO epochs, log every reward term, NMAC/LoWC counts, losses, KL and
entropy, and checkpoint (model, optimiser, both random generators, log position).
``resume`` continues exactly where the last checkpoint stopped: an interrupted
run loses at most the update in progress. Every ``eval_every`` updates the
greedy policy flies the fixed selection tables; the best one is kept as ``best.pt``.
At the end, ``best.pt`` flies the held-out tables (:mod:`deconflict.rl.heldout`),
which took no part in that choice, for the numbers a run reports (``heldout.json``).
With a mixture (:mod:`deconflict.rl.mixture`), each episode's table comes from a condition
drawn by weight; ``episodes.csv`` logs it and ``eval.csv`` each evaluation per condition.
A warm run (``init_model``) scores its initial policy first (:mod:`deconflict.rl.warm_start`).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import json
import logging
import multiprocessing as mp
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from deconflict.errors import InputError
from deconflict.rl.heldout import write_heldout
from deconflict.rl.mixture import condition_eval_rows, draw_picks, episode_rows
from deconflict.rl.model import (
    MarlHook,
    MarlPolicy,
    atomic_torch_save,
    check_finite,
    read_torch_file,
    save_model,
)
from deconflict.rl.network import AttentionActorCritic
from deconflict.rl.ppo import (
    Batch,
    RunningMeanStd,
    adapt_lr_scale,
    batch_diagnostics,
    clip_range,
    compute_gae,
    entropy_coef,
    kl_target,
    ppo_update,
    scale_rewards,
    step_size,
    update_ema,
)
from deconflict.rl.rewards import REWARD_TERMS
from deconflict.rl.rollout_worker import (
    RolloutRunner,
    RolloutWorkerDied,
    _episode_counts,
    _rollout_worker,
    _separation_counts,
    rollout_seed,
)
from deconflict.rl.tables import build_pool as build_pool  # re-exported: tests use it here
from deconflict.rl.tables import run_tables
from deconflict.rl.train_config import CAP_OFFSET, EVAL_COLUMNS, LOWC_WEIGHT, TrainConfig
from deconflict.rl.train_folder import TIMING_COLUMNS, CsvLog
from deconflict.rl.warm_start import score_start
from deconflict.sim import Episode

log = logging.getLogger(__name__)


def capped_score(table: Any, per: int, count: str, cap: float, pooled: float) -> float:
    """Selection score under ``--selection-cap``.

    Args:
        table: per-episode table of the selection set (:func:`~deconflict.metrics.episode_table`),
            ``per`` episodes of each selection capacity in order.
        per: selection tables per capacity.
        count: the NMAC column counted (``nmac_pair_steps`` or ``nmac_encounters``).
        cap: the most ``count`` per flight hour on the first capacity's tables.
        pooled: the score on all the tables (what an update over the cap is ranked by).

    Returns:
        ``count`` per fh + 1e-3 LoWC per fh on the tables after the first capacity's when the
        first capacity's ``count`` per fh is at most ``cap``; else :data:`CAP_OFFSET` + ``pooled``.
    """
    first, rest = table.iloc[:per], table.iloc[per:]
    if float(first[count].sum()) / float(first["flight_hours"].sum()) > cap:
        return CAP_OFFSET + pooled
    fh = float(rest["flight_hours"].sum())
    lowc = float(rest["lowc_pair_steps"].sum())
    return float(rest[count].sum()) / fh + LOWC_WEIGHT * lowc / fh


class Trainer:
    """A training run living in ``out`` (config, log, checkpoints, models)."""

    def __init__(self, cfg: TrainConfig, out: Path) -> None:
        self.cfg, self.out = cfg, out
        self.runner = RolloutRunner(cfg)
        self.network = self.runner.network
        self.sim_config = self.runner.sim_config
        self.simulator = self.runner.simulator
        self.detector = self.runner.detector
        self.spec = self.runner.spec
        torch.manual_seed(cfg.seed)
        self.net = AttentionActorCritic(self.spec.network)
        if self.runner.init_state is not None:  # warm start; a resumed checkpoint overrides
            self.net.load_state_dict(self.runner.init_state)
        self.ema: AttentionActorCritic | None = None
        """``--ppo ema_decay``: the moving average of the weights that selection flies."""
        if cfg.ppo.ema_decay > 0:
            self.ema = copy.deepcopy(self.net).requires_grad_(False)
        # fused: one kernel for every parameter, a quarter of the default loop's time per step
        # (a checkpoint records the flag, so a run from before it resumes on the loop it began)
        self.optimizer = torch.optim.Adam(
            self.net.parameters(), lr=cfg.ppo.learning_rate, eps=1e-5, fused=True
        )
        self.rng = np.random.default_rng(np.random.SeedSequence(cfg.seed).spawn(3)[0])
        self.torch_gen = torch.Generator().manual_seed(cfg.seed + 1)
        self.lr_scale = 1.0
        """``--ppo kl_adapt``: the factor of the next update's step size."""
        self.pool, self.eval_set = run_tables(cfg, self.runner.union)
        self.weights = np.array([c.weight for c in cfg.mixture or ()])
        """Mixture runs: the weight of each condition."""
        self.update = 0
        self.best_score = float("inf")
        self.reward_rms = RunningMeanStd()
        """Running moments of the discounted return (``--ppo norm_reward=true``)."""
        self.pending: dict[str, Any] | None = None
        """Pipelined runs: the rollout request of update ``self.update`` (picks, weights, seed),
        sent to the worker or to be sent; saved in the checkpoint so a resume re-flies it."""
        self._worker: Any = None
        self._conn: Any = None
        self._inflight = False
        self.saved_update = 0
        """Updates kept by the last checkpoint written or read."""
        self.log = CsvLog(out / "log.csv")
        self.timing = CsvLog(out / "timing.csv")
        self.logs = [self.log, self.timing]
        if cfg.mixture is not None:
            self.episode_log = CsvLog(out / "episodes.csv")
            """Mixture runs: the condition and table of every training episode."""
            self.logs.append(self.episode_log)
        if cfg.selection_names is not None:
            self.eval_log = CsvLog(out / "eval.csv")
            """Mixture runs and runs with ``selection_capacity``: every selection evaluation,
            per condition."""
            self.logs.append(self.eval_log)

    # ---- checkpoints -------------------------------------------------------------------------
    def save_checkpoint(self) -> None:
        """Everything needed to continue exactly (atomic write)."""
        data = {
            "update": self.update,
            "best_score": self.best_score,
            "net": self.net.state_dict(),
            **({} if self.ema is None else {"ema": self.ema.state_dict()}),
            "optimizer": self.optimizer.state_dict(),
            "rng": json.dumps(self.rng.bit_generator.state),
            "torch_gen": self.torch_gen.get_state(),
            "lr_scale": self.lr_scale,
            "reward_rms": torch.tensor(
                [self.reward_rms.count, self.reward_rms.mean, self.reward_rms.var],
                dtype=torch.float64,
            ),
        }
        if self.pending is not None:
            data["pending_picks"] = torch.from_numpy(np.asarray(self.pending["picks"]))
            data["pending_seed"] = int(self.pending["seed"])
            data["pending_weights"] = self.pending["weights"]
        # last.pt before the checkpoint: a kill between them leaves last.pt one update ahead,
        # and the resumed run writes that update's model again, identically
        save_model(self.out / "last.pt", self.net, self.spec, self._model_extra())
        atomic_torch_save(self.out / "checkpoint.pt", data)
        self.saved_update = self.update

    def restore(self) -> None:
        """Continue the run of ``out``: from its checkpoint, or from the start if a kill came
        before the first one (the rows of unfinished updates are dropped either way)."""
        if (self.out / "checkpoint.pt").exists():
            self.load_checkpoint()
        else:
            for one in self.logs:
                one.load(0)

    def load_checkpoint(self) -> None:
        """Restore the last checkpoint of ``out``."""
        path = self.out / "checkpoint.pt"
        if not path.exists():
            raise InputError("no checkpoint.pt to resume from", source=str(self.out))
        data = read_torch_file(path, "training checkpoint")
        try:
            check_finite(data["net"], path)
            self.update = int(data["update"])
            self.best_score = float(data["best_score"])
            self.net.load_state_dict(data["net"])
            if self.ema is not None:
                check_finite(data["ema"], path)
                self.ema.load_state_dict(data["ema"])
            self.optimizer.load_state_dict(data["optimizer"])
            self.rng.bit_generator.state = json.loads(data["rng"])
            self.torch_gen.set_state(data["torch_gen"])
            self.lr_scale = float(data.get("lr_scale", 1.0))  # checkpoints before kl_adapt: 1
            if "reward_rms" in data:  # checkpoints before the option: never used
                count, mean, var = (float(x) for x in data["reward_rms"])
                self.reward_rms = RunningMeanStd(count, mean, var)
            if "pending_picks" in data:
                self.pending = {
                    "picks": data["pending_picks"].numpy(),
                    "seed": int(data["pending_seed"]),
                    "weights": data["pending_weights"],
                }
        except InputError:
            raise
        except Exception as exc:  # a key missing, a tensor of the wrong shape, a bad state
            first = (str(exc).strip().splitlines() or [""])[0][:200]
            raise InputError(
                f"the checkpoint does not fit this run ({type(exc).__name__}: {first}): it is "
                "damaged or from another configuration; start a new run with --out",
                source=str(path),
            ) from None
        self.saved_update = self.update
        for one in self.logs:  # drop rows of an update that did not reach its checkpoint
            one.load(self.update)

    @property
    def selected(self) -> AttentionActorCritic:
        """The network that selection flies and ``best.pt`` keeps: the moving average of the
        weights with ``--ppo ema_decay``, else the trained weights."""
        return self.net if self.ema is None else self.ema

    def _model_extra(self) -> dict[str, Any]:
        return {"train_config": json.dumps(self.cfg.to_json()), "update": self.update}

    # ---- one update --------------------------------------------------------------------------
    def rollout(self, episodes: list[Episode]) -> tuple[Any, dict[str, float]]:
        """Fly ``episodes`` with the sampling policy here; return (rollout, separation counts)."""
        return self.runner.run(self.net, episodes, self.torch_gen)

    # ---- pipelined rollouts ------------------------------------------------------------------
    def _picks(self) -> np.ndarray:
        """Pool indices of one update's episodes: uniform over the pool, or with a mixture a
        condition by weight for each episode, then one of its tables."""
        n = self.cfg.episodes_per_update
        if self.cfg.mixture is None:
            return self.rng.integers(0, len(self.pool), n)
        return draw_picks(self.rng, self.weights, self.cfg.pool_per_condition, n)

    def _request(self, update: int) -> dict[str, Any]:
        """Rollout request of ``update``: its tables, sampling seed, and the current weights."""
        return {
            "picks": self._picks(),
            "seed": rollout_seed(self.cfg.seed, update),
            "weights": {k: v.detach().clone() for k, v in self.net.state_dict().items()},
        }

    def _send(self, request: dict[str, Any]) -> None:
        if self._worker is None:
            ctx = mp.get_context("spawn")
            self._conn, child = ctx.Pipe()
            self._worker = ctx.Process(
                target=_rollout_worker,
                args=(child, self.cfg.to_json(), self.pool, os.getpid()),
                daemon=True,
                name="deconflict-rollout",
            )
            self._worker.start()
            child.close()
        try:
            self._conn.send(request)
        except OSError as exc:  # BrokenPipeError: the worker is gone
            raise RolloutWorkerDied(f"the rollout worker process died ({exc})") from exc
        self._inflight = True

    def _receive(self) -> tuple[Any, dict[str, float], float]:
        try:
            out = self._conn.recv()
        except (EOFError, OSError) as exc:
            code = self._worker.exitcode if self._worker is not None else None
            raise RolloutWorkerDied(f"the rollout worker process died (exit code {code})") from exc
        self._inflight = False
        return out  # type: ignore[no-any-return]

    def close(self) -> None:
        """Stop the rollout worker of a pipelined run (if any)."""
        if self._worker is not None:
            with contextlib.suppress(OSError, EOFError):
                if self._inflight:
                    self._conn.recv()
                self._conn.send(None)
            self._worker.join(timeout=10)
            if self._worker.is_alive():
                self._worker.terminate()
            self._worker = None
            self._conn = None
            self._inflight = False

    def _pipelined_rollout(self) -> tuple[Any, dict[str, float], float, np.ndarray]:
        """Rollout of this update (flown meanwhile by the worker); sends the next request."""
        if self.pending is None:
            self.pending = self._request(self.update)
        if not self._inflight:
            self._send(self.pending)
        roll, counts, t_roll = self._receive()
        picks = np.asarray(self.pending["picks"])
        # The next update's episodes fly with the weights before this update (lag one).
        self.pending = self._request(self.update + 1)
        if self.update + 1 < self.cfg.updates:
            self._send(self.pending)
        return roll, counts, t_roll, picks

    def step(self) -> dict[str, float]:
        """One PPO update; returns its log row."""
        t0 = time.perf_counter()
        if self.cfg.pipeline:
            roll, counts, t_roll, picks = self._pipelined_rollout()
        else:
            picks = self._picks()
            roll, counts = self.rollout([self.pool[k] for k in picks])
            t_roll = time.perf_counter() - t0
        n_ep = len(picks)
        if self.cfg.mixture is not None:
            per = self.cfg.pool_per_condition
            self.episode_log.add_rows(episode_rows(self.update, picks, self.cfg.mixture, per))
        ppo = self.cfg.ppo
        rewards, reward_scale = roll.rewards, 1.0
        if ppo.norm_reward:
            rewards, reward_scale = scale_rewards(
                roll.rewards, roll.dones, roll.valid, ppo.gamma, self.reward_rms
            )
        adv, ret = compute_gae(
            rewards,
            roll.values,
            roll.dones,
            np.zeros(roll.rewards.shape[1]),
            ppo.gamma,
            ppo.gae_lambda,
        )
        v = roll.valid
        batch = Batch(
            own=torch.from_numpy(roll.own),
            intruders=torch.from_numpy(roll.intruders),
            mask=torch.from_numpy(roll.mask),
            actions=torch.from_numpy(roll.actions),
            logprobs=torch.from_numpy(roll.logprobs).float(),
            advantages=torch.from_numpy(adv[v]).float(),
            returns=torch.from_numpy(ret[v]).float(),
            values=torch.from_numpy(roll.values[v]).float(),
        )
        # a function of the update number and kl_adapt's factor (which the checkpoint keeps),
        # so a resume stays exact
        lr = step_size(ppo, self.update, self.cfg.updates, self.lr_scale)
        if ppo.anneal_lr or ppo.kl_adapt is not None:
            for group in self.optimizer.param_groups:
                group["lr"] = lr
        ent_coef = entropy_coef(ppo, self.update, self.cfg.updates)
        diagnostics = batch_diagnostics(batch)
        warm = self.update < ppo.value_warmup
        clip = clip_range(ppo, self.update, self.cfg.updates)
        step_cfg = dataclasses.replace(ppo, clip_coef=clip) if ppo.anneal_clip else ppo
        stats = ppo_update(
            self.net, self.optimizer, batch, step_cfg, self.torch_gen, ent_coef, warm
        )
        if self.ema is not None:
            update_ema(self.ema, self.net, ppo.ema_decay)
        target = kl_target(ppo, self.update, self.cfg.updates)
        adapt: dict[str, float] = {"clip_coef": clip} if ppo.anneal_clip else {}
        if target is not None:  # the step size of the next update
            adapt.update(kl_target=target, learning_rate=lr, lr_scale=self.lr_scale)
            self.lr_scale = adapt_lr_scale(self.lr_scale, stats["approx_kl"], target)
        wall = time.perf_counter() - t0
        row = {
            "update": self.update,
            "episodes": (self.update + 1) * self.cfg.episodes_per_update,
            "samples": int(v.sum()),
            "agents": roll.agents,
            "reward_per_agent": float(roll.rewards.sum()) / max(roll.agents, 1),
            **{f"reward_{k}": roll.terms[k] / max(roll.agents, 1) for k in REWARD_TERMS},
            "nmac_per_episode": counts["nmac_pair_steps"] / n_ep,
            "lowc_per_episode": counts["lowc_pair_steps"] / n_ep,
            "nmac_per_fh": counts["nmac_pair_steps"] / counts["flight_hours"],
            "lowc_per_fh": counts["lowc_pair_steps"] / counts["flight_hours"],
            **stats,
            **diagnostics,
            "ent_coef": ent_coef,
            "reward_scale": reward_scale,
            **adapt,
            "rollout_s": t_roll,
            "wall_s": wall,
            "episodes_per_s": n_ep / wall,
            "decisions_per_s": int(v.sum()) / wall,
        }
        self.update += 1
        return row

    def evaluate(self, log: bool = True) -> dict[str, float]:
        """Greedy policy on the fixed evaluation set: NMAC and LoWC per flight hour, delay
        (a mixture's per-condition rows go to ``eval.csv`` unless ``log`` is False)."""
        net = self.selected
        hook = MarlHook(
            MarlPolicy(net, self.spec), self.detector, self.network.aircraft, ceiling="max"
        )
        net.eval()
        result = self.simulator.run(self.eval_set, [hook])
        net.train()
        counts = _separation_counts(result, self.network, self.sim_config)
        names = self.cfg.selection_names
        per = self.cfg.selection_per_condition
        # per condition (None: one set; a cap needs several selection capacities, so a table)
        table = None if names is None else _episode_counts(result, self.network, self.sim_config)
        if table is not None and names is not None and log:
            encounters = self.cfg.mixture is None  # mixture runs keep their eval.csv columns
            self.eval_log.add_rows(
                condition_eval_rows(self.update - 1, table, names, per, encounters)
            )
        fh = counts["flight_hours"]
        count = "nmac_pair_steps" if self.cfg.selection_count == "intervals" else "nmac_encounters"
        score = counts[count] / fh + LOWC_WEIGHT * counts["lowc_pair_steps"] / fh
        if self.cfg.selection_cap is not None and table is not None:
            score = capped_score(table, per, count, self.cfg.selection_cap, score)
        return {
            "eval_nmac_per_fh": counts["nmac_pair_steps"] / fh,
            "eval_lowc_per_fh": counts["lowc_pair_steps"] / fh,
            "eval_airborne_delay_s": counts["airborne_delay_s"],
            "eval_score": score,
        }

    def train(self, on_update: Callable[[dict[str, float]], None] | None = None) -> None:
        """Run (or continue) until ``cfg.updates`` updates are done."""
        try:
            self._train(on_update)
        finally:
            self.close()

    def _train(self, on_update: Callable[[dict[str, float]], None] | None) -> None:
        if self.update == 0 and self.cfg.init_model is not None:
            score_start(self)
        while self.update < self.cfg.updates:
            row = self.step()
            row.update(dict.fromkeys(EVAL_COLUMNS, float("nan")))  # same columns every row
            if self.update % self.cfg.eval_every == 0 or self.update == self.cfg.updates:
                row.update(self.evaluate())
                if self.cfg.keep_evaluated:
                    kept = self.out / "evaluated" / f"update-{self.update - 1:05d}.pt"
                    kept.parent.mkdir(exist_ok=True)
                    save_model(kept, self.selected, self.spec, self._model_extra())
                if row["eval_score"] < self.best_score:
                    self.best_score = row["eval_score"]
                    save_model(self.out / "best.pt", self.selected, self.spec, self._model_extra())
            row["best_score"] = self.best_score
            self.log.add({k: v for k, v in row.items() if k not in TIMING_COLUMNS})
            self.timing.add({"update": row["update"], **{k: row[k] for k in TIMING_COLUMNS}})
            self.save_checkpoint()
            if on_update is not None:
                on_update(row)
        if self.cfg.heldout_episodes > 0:  # again on a resume: the same bytes, or a new best
            write_heldout(self.out, self.cfg, self.network, self.best_score)

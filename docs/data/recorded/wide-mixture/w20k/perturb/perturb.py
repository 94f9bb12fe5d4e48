"""How far does a fixed-table NMAC/fh move when a trained policy changes by less than one update?
(``../../PREREGISTERED-perturb.md``)

    python perturb.py CONFIG.json MODEL OUT.csv EPS[,EPS...] DRAWS ROOT[,ROOT...]

CONFIG.json is a run's ``config.json`` and MODEL one of its models. ROOT ``selection`` is the
run's own selection set (54 tables); a number is a fresh set of 10 tables of every condition
(270) drawn from that root as the run draws its selection set. For every EPS and each of DRAWS
draws, every tensor ``w`` of the network becomes ``w + EPS · rms(w) · N(0, 1)`` (draw ``k`` of
EPS index ``i`` from ``torch.Generator().manual_seed(1000 · i + k)``), and the perturbed policy
flies every set greedily as ``Trainer.evaluate`` flies it. The model itself (draw -1) is
flown first, twice, to check that its number is the run's and that flying is deterministic.

The size of each perturbation is measured on the states of one sampled rollout of the model
(one table of every condition of the selection set, the trainer's rollout): the mean
KL(π ‖ π') and the share of states whose greedy action changes. Rows are appended to OUT.csv as
they come (one per draw and set), so an interrupted run keeps what it flew.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import torch

from deconflict.rl.mixture import mixture_tables
from deconflict.rl.model import load_model
from deconflict.rl.tables import table_workers
from deconflict.rl.train import Trainer
from deconflict.rl.train_config import TrainConfig


def perturbed(state: dict[str, torch.Tensor], eps: float, seed: int) -> dict[str, torch.Tensor]:
    """``state`` with every tensor moved by ``eps`` times its own RMS times Gaussian noise."""
    if eps == 0.0:
        return state
    gen = torch.Generator().manual_seed(seed)
    out = {}
    for name, w in state.items():
        rms = w.float().pow(2).mean().sqrt()
        out[name] = w + eps * rms * torch.randn(w.shape, generator=gen, dtype=w.dtype)
    return out


def main() -> None:
    config, model, out = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
    epss = [float(e) for e in sys.argv[4].split(",")]
    draws, roots = int(sys.argv[5]), sys.argv[6].split(",")
    torch.set_num_threads(1)
    cfg = TrainConfig.from_json(json.loads(config.read_text(encoding="utf-8"))["train"])
    mix = cfg.mixture or ()
    n = len(mix)
    small = dataclasses.replace(cfg, pool_size=n, eval_episodes=n * 2)  # pool never flown here
    with_dcb = sum(c.capacity is not None for c in mix)
    net0, _, extra = load_model(model)
    base = {k: v.clone() for k, v in net0.state_dict().items()}
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        sets = {}
        for root in roots:
            seed, size = (
                (cfg.selection_seed, cfg.selection_per_condition)
                if root == "selection"
                else (int(root), 10)
            )
            sets[root] = mixture_tables(
                trainer.runner.union,
                mix,
                cfg.dcb_method,
                seed,
                size,
                table_workers(with_dcb * size),
            )
        # states of one sampled rollout of the model: one selection table of every condition
        trainer.net.load_state_dict(base)
        sel = sets.get("selection") or sets[roots[0]]
        roll, _ = trainer.rollout(sel[:: len(sel) // n][:n])
        states = (
            torch.from_numpy(roll.own),
            torch.from_numpy(roll.intruders),
            torch.from_numpy(roll.mask),
        )
        with torch.no_grad():
            logp0 = torch.log_softmax(trainer.net.logits(*states), -1)
        jobs = [(0, 0.0, -1)] * 2 + [(i, e, k) for i, e in enumerate(epss) for k in range(draws)]
        for i, eps, k in jobs:
            state = perturbed(base, eps, 1000 * i + k) if k >= 0 else base
            trainer.net.load_state_dict(state)
            with torch.no_grad():
                logp = torch.log_softmax(trainer.net.logits(*states), -1)
            kl = float((logp0.exp() * (logp0 - logp)).sum(-1).mean())
            flips = float((logp0.argmax(-1) != logp.argmax(-1)).float().mean())
            for root, tables in sets.items():
                trainer.eval_set = tables
                t1 = time.perf_counter()
                res = trainer.evaluate(log=False)
                row = {
                    "model": str(model),
                    "update": extra.get("update"),
                    "eps": eps,
                    "draw": k,
                    "root": root,
                    "tables": len(tables),
                    "states": len(logp0),
                    "kl": kl,
                    "greedy_flips": flips,
                    **res,
                    "fly_s": time.perf_counter() - t1,
                }
                pd.DataFrame([row]).to_csv(out, mode="a", header=not out.exists(), index=False)
                print(row, flush=True)


if __name__ == "__main__":
    main()

"""Does one update's approximate KL follow its step size? (``../../PREREGISTERED-kl.md``)

    python steps.py CONFIG.json MODEL OUT.csv

From the weights of MODEL and a fresh Adam, one update of the run's recipe (``Trainer.step``,
no pipeline, no annealing) is taken on the same 32 episodes (the run's first update's draw
from a pool of 2 tables per condition, the same rollout seed) at each step size
``f · learning_rate``, f from 1 down to 0. Recorded per f: the logged ``approx_kl`` (the mean of
(r − 1) − log r over the update's minibatch steps), the exact mean KL(π_before ‖ π_after) on the
update's own states, and the size of the weights' change. Rows are appended to OUT.csv.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import pandas as pd
import torch

from deconflict.rl.model import load_model
from deconflict.rl.train import Trainer
from deconflict.rl.train_config import TrainConfig

FACTORS = (1.0, 0.3, 0.1, 0.03, 0.01, 0.001, 0.0)


def main() -> None:
    config, model, out = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
    torch.set_num_threads(1)
    cfg = TrainConfig.from_json(json.loads(config.read_text(encoding="utf-8"))["train"])
    n = len(cfg.mixture or ())
    small = dataclasses.replace(cfg, pool_size=2 * n, eval_episodes=n, pipeline=False)
    net0, _, _ = load_model(model)
    start = {k: v.clone() for k, v in net0.state_dict().items()}
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        rng_state, gen_state = trainer.rng.bit_generator.state, trainer.torch_gen.get_state()
        for f in FACTORS:
            ppo = dataclasses.replace(
                cfg.ppo, learning_rate=max(f, 1e-30) * cfg.ppo.learning_rate, anneal_lr=False
            )
            trainer.cfg = dataclasses.replace(small, ppo=ppo)
            trainer.net.load_state_dict(start)
            trainer.optimizer = torch.optim.Adam(
                trainer.net.parameters(), lr=ppo.learning_rate, eps=1e-5, fused=True
            )
            trainer.rng.bit_generator.state = rng_state
            trainer.torch_gen.set_state(gen_state)
            trainer.update = 0
            captured: dict[str, torch.Tensor] = {}
            rollout = trainer.rollout

            def keep(episodes, _rollout=rollout, _captured=captured):  # type: ignore[no-untyped-def]
                roll, counts = _rollout(episodes)
                _captured["states"] = roll
                return roll, counts

            trainer.rollout = keep  # type: ignore[method-assign]
            row = trainer.step()
            trainer.rollout = rollout  # type: ignore[method-assign]
            roll = captured["states"]
            after = {k: v.clone() for k, v in trainer.net.state_dict().items()}
            states = [torch.from_numpy(x) for x in (roll.own, roll.intruders, roll.mask)]
            with torch.no_grad():
                after_logp = torch.log_softmax(trainer.net.logits(*states), -1)
                trainer.net.load_state_dict(start)
                start_logp = torch.log_softmax(trainer.net.logits(*states), -1)
            kl = float((start_logp.exp() * (start_logp - after_logp)).sum(-1).mean())
            moved = sum(float((after[k] - start[k]).pow(2).sum()) for k in start) ** 0.5
            res = {
                "factor": f,
                "learning_rate": ppo.learning_rate,
                "samples": row["samples"],
                "approx_kl": row["approx_kl"],
                "exact_kl": kl,
                "weight_change": moved,
                "clip_frac": row["clip_frac"],
                "epochs": row["epochs"],
            }
            pd.DataFrame([res]).to_csv(out, mode="a", header=not out.exists(), index=False)
            print(res, flush=True)


if __name__ == "__main__":
    main()

"""Fly trained policies greedily on selection-like table sets (``PREREGISTERED-noise.md``).

    python fly.py CONFIG.json PER ROOT[,ROOT...] OUT.csv MODEL [MODEL ...]

CONFIG.json is a run's ``config.json``. Each ROOT draws one table set as the run draws its
selection set (``mixture_tables``: PER tables of every condition of the run's mixture, MILP DCB
as the run plans it); ROOT ``selection`` is the run's own selection set, and ``A+B+...`` the sets
of roots A, B, ... flown as one (their numbers pooled over all the tables). Every MODEL flies every
set greedily, as the trainer's selection evaluation flies it (``Trainer.evaluate``). One row per
(model, set): the model's update, the set's tables, what ``Trainer.evaluate`` returns (NMAC/fh and
LoWC/fh pooled over the set's flight hours, airborne delay, the selection score) and the seconds
spent planning and flying. A run with ``--ppo ema_decay`` kept the moving average of its
weights, and its models fly as its selection flew them (``Trainer.selected``). Rows are appended
to OUT.csv as they come, so an interrupted run keeps what it flew.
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


def main() -> None:
    config, per, roots, out = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3], Path(sys.argv[4])
    models = [Path(m) for m in sys.argv[5:]]
    torch.set_num_threads(1)
    cfg = TrainConfig.from_json(json.loads(config.read_text(encoding="utf-8"))["train"])
    n = len(cfg.mixture or ())
    # a one-table pool: the pool is never flown here, only the trainer's evaluation is used
    small = dataclasses.replace(cfg, pool_size=n, eval_episodes=n * 2)
    mix = cfg.mixture or ()
    with_dcb = sum(c.capacity is not None for c in mix)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        for root in roots.split(","):
            t0 = time.perf_counter()
            if root == "selection":
                seeds, size = [cfg.selection_seed], cfg.selection_per_condition
            else:
                seeds, size = [int(r) for r in root.split("+")], per
            trainer.eval_set = [
                episode
                for seed in seeds
                for episode in mixture_tables(
                    trainer.runner.union, mix, cfg.dcb_method, seed, size,
                    table_workers(with_dcb * size),
                )
            ]
            plan_s = time.perf_counter() - t0
            for path in models:
                net, _, extra = load_model(path)
                trainer.selected.load_state_dict(net.state_dict())  # with ema_decay: the average
                t1 = time.perf_counter()
                res = trainer.evaluate(log=False)
                row = {
                    "model": str(path),
                    "update": extra.get("update"),
                    "root": root,
                    "tables": len(trainer.eval_set),
                    **res,
                    "plan_s": plan_s,
                    "fly_s": time.perf_counter() - t1,
                }
                pd.DataFrame([row]).to_csv(out, mode="a", header=not out.exists(), index=False)
                print(row, flush=True)


if __name__ == "__main__":
    main()

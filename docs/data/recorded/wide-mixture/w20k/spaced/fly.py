"""Fly kept models on a run's fresh tables, as the run planned them or with the saved spaced
plans (``../../PREREGISTERED-spaced.md``).

    python fly.py CONFIG.json PER ROOT PLANS.csv.gz OUT.csv SET:MODEL [SET:MODEL ...]

The tables are ``mixture_tables`` at ROOT with PER tables per condition (as ``../noise/fly.py``
draws root 80000), which must give the release times PLANS.csv.gz holds as ``release_s``
(``plan.py``); SET ``standard`` flies them, SET ``spaced`` flies the same schedules released at
``spaced_release_s``. Every MODEL flies greedily as ``Trainer.evaluate`` flies the selection
set. One row per (model, set, table): the model's update (the file's ``update``: updates done),
the table's condition (its index in the run's mixture), flight hours, NMAC and LoWC decision
intervals (what the selection curve counts), NMAC encounters and the mean airborne delay. Rows
are appended to OUT.csv as they come, so an interrupted run keeps what it flew.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from deconflict.rl.mixture import mixture_tables
from deconflict.rl.model import MarlHook, MarlPolicy, load_model
from deconflict.rl.rollout_worker import _episode_counts
from deconflict.rl.tables import table_workers
from deconflict.rl.train import Trainer
from deconflict.rl.train_config import TrainConfig
from deconflict.sim.state import Episode

COLUMNS = ["flight_hours", "nmac_pair_steps", "lowc_pair_steps", "nmac_encounters"]


def table_sets(tables: list[Episode], plans: pd.DataFrame, per: int) -> dict[str, list[Episode]]:
    """The drawn tables as planned, and with the spaced release times; the drawn ones must be
    those ``plan.py`` saved."""
    spaced = []
    for i, episode in enumerate(tables):
        rows = plans[(plans["condition"] == i // per) & (plans["table"] == i % per)]
        release = np.asarray(episode.release_s, dtype=float)
        if len(rows) != len(release) or not np.allclose(
            rows["release_s"].to_numpy(), release, rtol=0, atol=2e-6
        ):
            raise SystemExit(f"table {i}: the drawn plan is not the one in the plans file")
        spaced.append(Episode(episode.schedule, rows["spaced_release_s"].to_numpy()))
    return {"standard": tables, "spaced": spaced}


def main() -> None:
    config, per, root = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    plans, out = pd.read_csv(sys.argv[4]), Path(sys.argv[5])
    specs = [spec.split(":", 1) for spec in sys.argv[6:]]
    torch.set_num_threads(1)
    cfg = TrainConfig.from_json(json.loads(config.read_text(encoding="utf-8"))["train"])
    mix = cfg.mixture or ()
    n = len(mix)
    small = dataclasses.replace(cfg, pool_size=n, eval_episodes=n * 2)
    with_dcb = sum(c.capacity is not None for c in mix)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        drawn = mixture_tables(
            trainer.runner.union, mix, cfg.dcb_method, root, per, table_workers(with_dcb * per)
        )
        sets = table_sets(drawn, plans, per)
        for name, path in specs:
            net, _, extra = load_model(Path(path))
            net.eval()
            hook = MarlHook(
                MarlPolicy(net, trainer.spec),
                trainer.detector,
                trainer.network.aircraft,
                ceiling="max",
            )
            t1 = time.perf_counter()
            result = trainer.simulator.run(sets[name], [hook])
            table = _episode_counts(result, trainer.network, trainer.sim_config)
            rows = pd.DataFrame(
                {
                    "model": path,
                    "update": int(extra["update"]),
                    "set": name,
                    "table": np.arange(len(drawn)),
                    "condition": np.repeat(np.arange(n), per),
                    **{c: table[c].to_numpy() for c in COLUMNS},
                    "airborne_delay_s": table["airborne_delay_s"].to_numpy(),
                }
            )
            rows.to_csv(out, mode="a", header=not out.exists(), index=False, float_format="%.6g")
            pooled = rows["nmac_pair_steps"].sum() / rows["flight_hours"].sum()
            print(
                extra["update"],
                name,
                f"{pooled:.6f}",
                f"{time.perf_counter() - t1:.1f}s",
                flush=True,
            )


if __name__ == "__main__":
    main()

"""Fly kept models of one run on large fresh table sets (``../../PREREGISTERED-step.md``).

    python probe.py CONFIG.json PER ROOT[,ROOT...] OUT.csv MODEL [MODEL ...]

CONFIG.json is a run's ``config.json``. Each ROOT draws one table set as the run draws its
selection set (``mixture_tables``: PER tables of every condition of the run's mixture, MILP DCB
as the run plans it). Every MODEL flies every set greedily, as ``Trainer.evaluate`` flies it.
A MODEL is a kept ``.pt`` file, or ``A.pt@ALPHA@B.pt``: the weights (1 - ALPHA) A + ALPHA B.
A MODEL may carry a reference, ``MODEL=REF.pt``: at every decision of MODEL's flights, REF's
greedy advisories on the same inputs are computed too (never applied) and the decisions where
they differ are counted.

One row per (model, root, table): the model's row of ``log.csv`` (an interpolation's
``A+ALPHA``), REF's, the table's condition (its index in the run's mixture), flight hours,
NMAC decision intervals (``nmac_pair_steps``, what the selection curve counts), NMAC
encounters (entries into 150 m), LoWC intervals, the mean airborne delay, how many airborne
decisions were slow-down, hold and speed-up, and (with a reference) how many differed from
REF's. Rows are appended to OUT.csv as they come, so an interrupted run keeps what it flew.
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
from deconflict.sim.state import Controls, TrafficState
from deconflict.tactical.policy import Advisory, advisory_targets


class CountingHook(MarlHook):
    """The greedy policy's advisories, counted per episode (and compared with a reference's)."""

    def __init__(self, policy, detector, aircraft, episodes, reference=None):
        super().__init__(policy, detector, aircraft, ceiling="max")
        self.reference = reference
        self.counts = np.zeros((episodes, 3), dtype=np.int64)
        self.differ = np.zeros(episodes, dtype=np.int64)

    def __call__(self, t_s: float, state: TrafficState):
        air = state.airborne
        if not air.any():
            return None
        features = self.inputs(state).features
        actions = self.policy.act_inputs(features)
        episode = np.nonzero(air)[0]
        for k in range(3):
            self.counts[:, k] += np.bincount(episode[actions == k], minlength=len(self.counts))
        if self.reference is not None:
            other = self.reference.act_inputs(features)
            self.differ += np.bincount(episode[other != actions], minlength=len(self.differ))
        advisories = np.full(state.shape, Advisory.HOLD, dtype=np.int8)
        advisories[air] = actions
        targets = advisory_targets(
            advisories, air, state.target_mps, state.cruise_mps, self.aircraft, self.ceiling
        )
        return Controls(target_speed_mps=targets)


def weights(spec: str):
    """A model's network and its row of ``log.csv`` (a kept model's file number; the file's
    own ``update`` counts updates done, one more; an interpolation's is ``A+ALPHA``)."""
    if "@" in spec:
        a, alpha, b = spec.split("@")
        net_a, _, extra_a = load_model(Path(a))
        net_b, _, _ = load_model(Path(b))
        mix = {
            k: (1 - float(alpha)) * v + float(alpha) * net_b.state_dict()[k]
            for k, v in net_a.state_dict().items()
        }
        net_a.load_state_dict(mix)
        return net_a, f"{extra_a['update'] - 1}+{alpha}"
    net, _, extra = load_model(Path(spec))
    return net, str(extra["update"] - 1)


def main() -> None:
    config, per, roots, out = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3], Path(sys.argv[4])
    models = sys.argv[5:]
    torch.set_num_threads(1)
    cfg = TrainConfig.from_json(json.loads(config.read_text(encoding="utf-8"))["train"])
    mix = cfg.mixture or ()
    names = cfg.selection_names or ()
    n = len(mix)
    small = dataclasses.replace(cfg, pool_size=n, eval_episodes=n * 2)
    with_dcb = sum(c.capacity is not None for c in mix)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        for root in roots.split(","):
            t0 = time.perf_counter()
            tables = mixture_tables(
                trainer.runner.union,
                mix,
                cfg.dcb_method,
                int(root),
                per,
                table_workers(with_dcb * per),
            )
            plan_s = time.perf_counter() - t0
            for spec in models:
                main_spec, _, ref_spec = spec.partition("=")
                net, update = weights(main_spec)
                net.eval()
                reference, ref_update = None, ""
                if ref_spec:
                    ref_net, _, ref_extra = load_model(Path(ref_spec))
                    ref_net.eval()
                    reference, ref_update = (
                        MarlPolicy(ref_net, trainer.spec),
                        str(ref_extra["update"] - 1),
                    )
                hook = CountingHook(
                    MarlPolicy(net, trainer.spec),
                    trainer.detector,
                    trainer.network.aircraft,
                    len(tables),
                    reference,
                )
                t1 = time.perf_counter()
                result = trainer.simulator.run(tables, [hook])
                table = _episode_counts(result, trainer.network, trainer.sim_config)
                fly_s = time.perf_counter() - t1
                condition = np.repeat(np.arange(len(names)), per)
                rows = pd.DataFrame(
                    {
                        "update": update,
                        "reference": ref_update,
                        "root": int(root),
                        "table": np.arange(len(tables)),
                        "condition": condition,
                        "flight_hours": table["flight_hours"].to_numpy(),
                        "nmac_pair_steps": table["nmac_pair_steps"].to_numpy(),
                        "nmac_encounters": table["nmac_encounters"].to_numpy(),
                        "lowc_pair_steps": table["lowc_pair_steps"].to_numpy(),
                        "airborne_delay_s": table["airborne_delay_s"].to_numpy(),
                        "slow": hook.counts[:, 0],
                        "hold": hook.counts[:, 1],
                        "up": hook.counts[:, 2],
                        "differ": hook.differ,
                    }
                )
                rows.to_csv(
                    out, mode="a", header=not out.exists(), index=False, float_format="%.6g"
                )
                pooled = rows["nmac_pair_steps"].sum() / rows["flight_hours"].sum()
                print(
                    update,
                    root,
                    f"{pooled:.4f}",
                    f"plan {plan_s:.1f}s fly {fly_s:.1f}s",
                    flush=True,
                )


if __name__ == "__main__":
    main()

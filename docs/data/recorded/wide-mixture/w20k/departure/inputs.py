"""The inputs of lone departures' first decisions (``../../PREREGISTERED-departure.md``).

    python inputs.py CONFIG.json ROOT PER MODEL OUT.csv

MODEL (a kept ``.pt``) flies the table set of ROOT (PER tables of every condition of the run's
mixture, as ``../step/probe.py`` draws it). At every flight's first airborne decision its own
features are noted, with its route, its cruise speed and its intruders' count. One row per
(route, cruise speed): how many flights, how many of them had no intruder at that decision, and
the commonest own-feature row among those (``own_*``) with how many flights had exactly it.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from deconflict.rl.mixture import mixture_tables
from deconflict.rl.model import MarlHook, MarlPolicy, load_model
from deconflict.rl.observations import OWN_FEATURES
from deconflict.rl.tables import table_workers
from deconflict.rl.train import Trainer
from deconflict.rl.train_config import TrainConfig
from deconflict.units import KT_TO_MPS


class FirstDecisions(MarlHook):
    """The policy's advisories, noting every flight's first airborne decision."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.seen: np.ndarray | None = None
        self.rows: list[dict] = []

    def __call__(self, t_s, state):
        air = state.airborne
        if self.seen is None:
            self.seen = np.zeros(state.shape, dtype=bool)
        if air.any():
            features = self.inputs(state).features
            episode, slot = np.nonzero(air)
            new = ~self.seen[episode, slot]
            for i in np.flatnonzero(new):
                e, a = episode[i], slot[i]
                self.rows.append({
                    "route": int(state.route[e, a]),
                    "cruise_kt": round(float(state.cruise_mps[e, a]) / KT_TO_MPS),
                    "intruders": int(features.mask[i].sum()),
                    **{f"own_{n}": float(features.own[i, k]) for k, n in enumerate(OWN_FEATURES)},
                })
            self.seen |= air
        return super().__call__(t_s, state)


def main() -> None:
    config, root, per, model, out = sys.argv[1:6]
    torch.set_num_threads(1)
    cfg = TrainConfig.from_json(json.loads(Path(config).read_text(encoding="utf-8"))["train"])
    mix = cfg.mixture or ()
    small = dataclasses.replace(cfg, pool_size=len(mix), eval_episodes=len(mix) * 2)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        with_dcb = sum(c.capacity is not None for c in mix)
        tables = mixture_tables(
            trainer.runner.union, mix, cfg.dcb_method, int(root), int(per),
            table_workers(with_dcb * int(per)),
        )
        net, _, _ = load_model(Path(model))
        net.eval()
        hook = FirstDecisions(
            MarlPolicy(net, trainer.spec), trainer.detector, trainer.network.aircraft, "max"
        )
        trainer.simulator.run(tables, [hook])
        routes = trainer.network.route_ids
    first = pd.DataFrame(hook.rows)
    own = [f"own_{n}" for n in OWN_FEATURES]
    rows = []
    for (route, kt), group in first.groupby(["route", "cruise_kt"]):
        lone = group[group["intruders"] == 0]
        top = lone.groupby(own).size()
        rows.append({
            "route": routes[route], "cruise_kt": kt, "flights": len(group), "lone": len(lone),
            "at_commonest": int(top.max()) if len(top) else 0,
            **dict(zip(own, top.idxmax() if len(top) else [np.nan] * len(own), strict=True)),
        })
    pd.DataFrame(rows).to_csv(out, index=False, float_format="%.9g")


if __name__ == "__main__":
    main()

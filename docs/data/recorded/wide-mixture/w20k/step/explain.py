"""Which greedy decisions the cliff of ``../../PREREGISTERED-step.md`` flips (not registered:
written after R4 placed the cliff between alpha = 0.25 and 0.375).

    python explain.py CONFIG.json ROOT PER OUT.csv FLY_SPEC REF_SPEC

FLY_SPEC flies the table set of ROOT (PER tables of every condition, as ``probe.py`` draws it);
REF_SPEC's greedy advisories on the same inputs are computed at every decision. One row per
airborne decision where they differ: the table, its condition, the time, the two advisories,
the own features and the intruders' count and nearest distance, and the nearest intruder's
features. A last row per table (``kind`` = ``all``) counts that table's airborne decisions.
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from probe import weights  # noqa: E402

from deconflict.rl.mixture import mixture_tables  # noqa: E402
from deconflict.rl.model import MarlHook, MarlPolicy  # noqa: E402
from deconflict.rl.observations import INTRUDER_FEATURES, OWN_FEATURES  # noqa: E402
from deconflict.rl.tables import table_workers  # noqa: E402
from deconflict.rl.train import Trainer  # noqa: E402
from deconflict.rl.train_config import TrainConfig  # noqa: E402
from deconflict.sim.state import Controls  # noqa: E402
from deconflict.tactical.policy import Advisory, advisory_targets  # noqa: E402


class FlipHook(MarlHook):
    def __init__(self, policy, reference, detector, aircraft, per):
        super().__init__(policy, detector, aircraft, ceiling="max")
        self.reference, self.per, self.rows, self.totals = reference, per, [], None

    def __call__(self, t_s, state):
        air = state.airborne
        if not air.any():
            return None
        f = self.inputs(state).features
        act = self.policy.act_inputs(f)
        other = self.reference.act_inputs(f)
        episode, slot = np.nonzero(air)
        if self.totals is None:
            self.totals = np.zeros(state.shape[0], dtype=np.int64)
        self.totals += np.bincount(episode, minlength=state.shape[0])
        for i in np.flatnonzero(act != other):
            mask = f.mask[i]
            dist = np.where(mask, f.intruders[i, :, INTRUDER_FEATURES.index("distance")], np.inf)
            near = int(dist.argmin()) if mask.any() else -1
            row = {
                "kind": "flip", "table": int(episode[i]), "condition": int(episode[i]) // self.per,
                "t_s": t_s, "slot": int(slot[i]), "fly": int(act[i]), "ref": int(other[i]),
                "intruders": int(mask.sum()),
                **{f"own_{n}": float(f.own[i, k]) for k, n in enumerate(OWN_FEATURES)},
            }
            for k, n in enumerate(INTRUDER_FEATURES):
                row[f"near_{n}"] = float(f.intruders[i, near, k]) if near >= 0 else np.nan
            self.rows.append(row)
        advisories = np.full(state.shape, Advisory.HOLD, dtype=np.int8)
        advisories[air] = act
        targets = advisory_targets(
            advisories, air, state.target_mps, state.cruise_mps, self.aircraft, self.ceiling
        )
        return Controls(target_speed_mps=targets)


def main() -> None:
    config, root, per, out = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    torch.set_num_threads(1)
    cfg = TrainConfig.from_json(json.loads(config.read_text(encoding="utf-8"))["train"])
    mix = cfg.mixture or ()
    small = dataclasses.replace(cfg, pool_size=len(mix), eval_episodes=len(mix) * 2)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        with_dcb = sum(c.capacity is not None for c in mix)
        tables = mixture_tables(
            trainer.runner.union, mix, cfg.dcb_method, root, per, table_workers(with_dcb * per)
        )
        fly, _ = weights(sys.argv[5])
        ref, _ = weights(sys.argv[6])
        fly.eval()
        ref.eval()
        hook = FlipHook(
            MarlPolicy(fly, trainer.spec), MarlPolicy(ref, trainer.spec), trainer.detector,
            trainer.network.aircraft, per,
        )
        trainer.simulator.run(tables, [hook])
    rows = pd.DataFrame(hook.rows)
    totals = pd.DataFrame({
        "kind": "all", "table": np.arange(len(hook.totals)),
        "condition": np.arange(len(hook.totals)) // per, "decisions": hook.totals,
    })
    pd.concat([rows, totals]).to_csv(out, index=False, float_format="%.9g")


if __name__ == "__main__":
    main()

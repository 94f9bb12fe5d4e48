"""Fly a kept model with one decision forced (``../../PREREGISTERED-step.md``, the intervention).

    python force.py CONFIG.json PER ROOT[,ROOT...] FLIPS.csv.gz OUT.csv MODEL=ADVISORY [...]

The forced input is the commonest own-feature row of FLIPS's lone flips (``margin.py``'s): at
every decision whose own features are exactly that row and that has no intruder, the advisory
is ADVISORY (0 slow-down, 1 hold, 2 speed-up) instead of the model's greedy one; every other
decision is the model's. One row per (model, forced advisory, root): the tables, flight hours,
NMAC intervals and encounters, and how many decisions were forced and how many of those the
model would have taken otherwise.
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
from deconflict.rl.observations import OWN_FEATURES  # noqa: E402
from deconflict.rl.rollout_worker import _episode_counts  # noqa: E402
from deconflict.rl.tables import table_workers  # noqa: E402
from deconflict.rl.train import Trainer  # noqa: E402
from deconflict.rl.train_config import TrainConfig  # noqa: E402
from deconflict.sim.state import Controls  # noqa: E402
from deconflict.tactical.policy import Advisory, advisory_targets  # noqa: E402


class ForcedHook(MarlHook):
    def __init__(self, policy, detector, aircraft, row: np.ndarray, advisory: int):
        super().__init__(policy, detector, aircraft, ceiling="max")
        self.row, self.advisory, self.forced, self.changed = row, advisory, 0, 0

    def __call__(self, t_s, state):
        air = state.airborne
        if not air.any():
            return None
        f = self.inputs(state).features
        act = self.policy.act_inputs(f)
        hit = (f.own == self.row).all(axis=1) & ~f.mask.any(axis=1)
        self.forced += int(hit.sum())
        self.changed += int((act[hit] != self.advisory).sum())
        act[hit] = self.advisory
        advisories = np.full(state.shape, Advisory.HOLD, dtype=np.int8)
        advisories[air] = act
        targets = advisory_targets(
            advisories, air, state.target_mps, state.cruise_mps, self.aircraft, self.ceiling
        )
        return Controls(target_speed_mps=targets)


def main() -> None:
    config, per, roots, flips, out = sys.argv[1:6]
    torch.set_num_threads(1)
    cfg = TrainConfig.from_json(json.loads(Path(config).read_text(encoding="utf-8"))["train"])
    mix = cfg.mixture or ()
    small = dataclasses.replace(cfg, pool_size=len(mix), eval_episodes=len(mix) * 2)
    table = pd.read_csv(flips)
    own = [f"own_{n}" for n in OWN_FEATURES]
    lone = table[(table["kind"] == "flip") & (table["intruders"] == 0)]
    row = np.asarray(lone.groupby(own).size().idxmax(), dtype=np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        with_dcb = sum(c.capacity is not None for c in mix)
        for root in roots.split(","):
            tables = mixture_tables(
                trainer.runner.union, mix, cfg.dcb_method, int(root), int(per),
                table_workers(with_dcb * int(per)),
            )
            for spec in sys.argv[6:]:
                model, advisory = spec.rsplit("=", 1)
                net, label = weights(model)
                net.eval()
                hook = ForcedHook(
                    MarlPolicy(net, trainer.spec), trainer.detector, trainer.network.aircraft,
                    row, int(advisory),
                )
                result = trainer.simulator.run(tables, [hook])
                counts = _episode_counts(result, trainer.network, trainer.sim_config)
                rec = {
                    "update": label, "forced": int(advisory), "root": int(root),
                    "tables": len(tables), "flight_hours": counts["flight_hours"].sum(),
                    "nmac_pair_steps": counts["nmac_pair_steps"].sum(),
                    "nmac_encounters": counts["nmac_encounters"].sum(),
                    "forced_decisions": hook.forced, "changed_decisions": hook.changed,
                }
                pd.DataFrame([rec]).to_csv(
                    out, mode="a", header=not Path(out).exists(), index=False, float_format="%.6g"
                )
                print(rec, flush=True)


if __name__ == "__main__":
    main()

"""The first five advisories of lone 66-kt departures on route D (not registered: written after
the intervention of ``../../PREREGISTERED-step.md`` came out asymmetric).

    python sequence.py CONFIG.json FLIPS.csv.gz OUT.csv

Rows 859, 849 with hold forced at the one input (``force.py``'s forcing) and 849 fly the 180
tables of ``icm-paper-v1`` with DCB at C = 1-5 of root 90000 (20 per condition). For every
flight on ``icm-paper-v1``'s route D at 66 kt whose first airborne decision has no intruder and
the speed of its cruise, the advisories of its first five decisions on route D's first leg.
One row per (flight case, sequence): how many flights flew it (0 slow-down, 1 hold, 2 speed-up).
"""

from __future__ import annotations

import collections
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from force import ForcedHook  # noqa: E402
from probe import weights  # noqa: E402

from deconflict.rl.mixture import mixture_tables  # noqa: E402
from deconflict.rl.model import MarlPolicy  # noqa: E402
from deconflict.rl.observations import OWN_FEATURES  # noqa: E402
from deconflict.rl.train import Trainer  # noqa: E402
from deconflict.rl.train_config import TrainConfig  # noqa: E402
from deconflict.units import KT_TO_MPS  # noqa: E402

ROUTE_D = "icm-paper-v1/D"
CASES = (("859", 859, None), ("849, hold forced", 849, 1), ("849", 849, None))
"""(case, kept model's row, advisory forced at the one input or None)."""


class Sequences(ForcedHook):
    """``ForcedHook``'s flights, noting each route-D 66-kt flight's advisories on its first leg."""

    def __init__(self, *args, route: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.route, self.log = route, collections.defaultdict(list)

    def __call__(self, t_s, state):
        air = state.airborne
        if air.any():
            f = self.inputs(state).features
            act = self.policy.act_inputs(f)
            act[(f.own == self.row).all(axis=1) & ~f.mask.any(axis=1)] = self.advisory
            episode, slot = np.nonzero(air)
            mine = (state.route[episode, slot] == self.route) & (
                np.round(state.cruise_mps[episode, slot] / KT_TO_MPS) == 66
            )
            first_leg = f.own[:, OWN_FEATURES.index("heading_cos")] > 0.5  # NE, before N_1
            for i in np.flatnonzero(mine & first_leg):
                self.log[(episode[i], slot[i])].append(
                    (int(act[i]), float(f.own[i, 1]), int(f.mask[i].sum()))
                )
        return super().__call__(t_s, state)


def main() -> None:
    config, flips, out = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3])
    torch.set_num_threads(1)
    run = config.parent / "evaluated"
    cfg = TrainConfig.from_json(json.loads(config.read_text(encoding="utf-8"))["train"])
    small = dataclasses.replace(cfg, pool_size=27, eval_episodes=54)
    table = pd.read_csv(flips)
    own = [f"own_{n}" for n in OWN_FEATURES]
    lone = table[(table["kind"] == "flip") & (table["intruders"] == 0)]
    row = np.asarray(lone.groupby(own).size().idxmax(), dtype=np.float32)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        mix = (cfg.mixture or ())[:9]  # icm-paper-v1 with DCB at C = 1, 3, 5
        tables = mixture_tables(trainer.runner.union, mix, cfg.dcb_method, 90000, 20, 2)
        route = trainer.network.route_ids.index(ROUTE_D)
        cruise_66 = float(trainer.spec.scales.speed(np.float64(66 * KT_TO_MPS)))
        for case, update, advisory in CASES:
            net, _ = weights(str(run / f"update-{update:05d}.pt"))
            net.eval()
            hook = Sequences(
                MarlPolicy(net, trainer.spec), trainer.detector, trainer.network.aircraft, row,
                -1 if advisory is None else advisory, route=route,
            )
            if advisory is None:  # no forcing: an impossible row
                hook.row = np.full_like(row, np.nan)
            trainer.simulator.run(tables, [hook])
            seqs = [
                "".join(str(a) for a, _, _ in v[:5])
                for v in hook.log.values()
                if abs(v[0][1] - cruise_66) < 1e-4 and v[0][2] == 0
            ]
            for seq, n in collections.Counter(seqs).most_common():
                rows.append({"case": case, "sequence": seq, "flights": n})
    pd.DataFrame(rows).to_csv(out, index=False)
    print(pd.DataFrame(rows).to_string())


if __name__ == "__main__":
    main()

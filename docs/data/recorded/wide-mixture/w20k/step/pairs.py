"""NMAC encounters by the routes of their two flights, for the models either side of the cliff
of ``../../PREREGISTERED-step.md`` (not registered: written after R4 placed the cliff).

    python pairs.py CONFIG.json ROOT PER OUT.csv SPEC [SPEC ...]

Every SPEC (as ``probe.py`` reads it) flies the table set of ROOT (PER tables of every
condition). One row per (model, NMAC encounter): its table and condition, the start of the
encounter, and each of the two flights' route, cruise speed and departure time (``_a``,
``_b`` as the event log orders them). OUT.csv's ``-hours`` twin: each
condition's flight hours per model.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import pandas as pd
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from probe import weights  # noqa: E402

from deconflict.metrics.tables import event_table, flight_table  # noqa: E402
from deconflict.rl.mixture import mixture_tables  # noqa: E402
from deconflict.rl.model import MarlHook, MarlPolicy  # noqa: E402
from deconflict.rl.tables import table_workers  # noqa: E402
from deconflict.rl.train import Trainer  # noqa: E402
from deconflict.rl.train_config import TrainConfig  # noqa: E402

KEEP = [
    "update", "episode", "condition", "start_s", "min_distance_m",
    *(f"{c}_{s}" for s in ("a", "b") for c in ("route", "cruise_speed_kt", "departure_s")),
]


def main() -> None:
    config, root, per, out = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    torch.set_num_threads(1)
    cfg = TrainConfig.from_json(json.loads(config.read_text(encoding="utf-8"))["train"])
    mix = cfg.mixture or ()
    names = cfg.selection_names or ()
    small = dataclasses.replace(cfg, pool_size=len(mix), eval_episodes=len(mix) * 2)
    rows, hour_rows = [], []
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(small, Path(tmp))
        with_dcb = sum(c.capacity is not None for c in mix)
        tables = mixture_tables(
            trainer.runner.union, mix, cfg.dcb_method, root, per, table_workers(with_dcb * per)
        )
        for spec in sys.argv[5:]:
            net, label = weights(spec)
            net.eval()
            hook = MarlHook(
                MarlPolicy(net, trainer.spec), trainer.detector, trainer.network.aircraft, "max"
            )
            result = trainer.simulator.run(tables, [hook])
            flights = flight_table(result, trainer.network)
            events = event_table(result)
            events = events[events["level"] == "nmac"].copy()
            keyed = flights.set_index(["episode", "flight_index"])
            for side in ("a", "b"):
                at = list(zip(events["episode"], events[f"index_{side}"], strict=True))
                for col in ("route", "cruise_speed_kt", "departure_s"):
                    events[f"{col}_{side}"] = keyed.loc[at, col].to_numpy()
            events = events.assign(update=label, condition=events["episode"] // per)
            rows.append(events[KEEP])
            hours = flights.groupby(flights["episode"] // per)["airborne_time_s"].sum() / 3600
            hour_rows.append(pd.DataFrame({
                "update": label, "condition": hours.index, "name": [names[c] for c in hours.index],
                "flight_hours": hours.to_numpy(),
            }))
            print(label, len(events), flush=True)
    pd.concat(rows).to_csv(out, index=False, float_format="%.6g")
    hours_out = str(out).removesuffix(".csv") + "-hours.csv"
    pd.concat(hour_rows).to_csv(hours_out, index=False, float_format="%.6g")


if __name__ == "__main__":
    main()

"""Re-plan a run's fresh table set with a minimum spacing at resources
(``../../PREREGISTERED-spaced.md``).

    python plan.py CONFIG.json PER ROOT SPACING LIMIT OUT.csv.gz

CONFIG.json is a run's ``config.json``. The schedules are those of ``mixture_tables`` at ROOT
with PER tables per condition of the run's mixture (``condition_tables``, condition k drawing
child k of ROOT, as the run draws its tables). Every table of a condition with DCB is planned
twice: as the run plans it (the MILP at the condition's capacity) and by the MILP at the same
capacity with ``min_spacing_s`` = SPACING and ``time_limit_s`` = LIMIT. The MILP with spacing
stops at its time limit, so its plans depend on the machine's speed: they are saved, and the
flights read them from OUT rather than planning again. Conditions without DCB keep the
departure separation Δ (the same release times in both). One row per (condition, table,
flight): its route (in its own network) and cruise speed, the scheduled departure, both
release times, and the spaced plan's MILP status and gap.
Conditions are planned in two worker processes.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from deconflict.airspace.scenarios import load_scenario
from deconflict.rl.mixture import Condition, condition_tables, in_table_workers
from deconflict.rl.train_config import TrainConfig
from deconflict.strategic import StrategicOptions, make_planner


def plan_condition(job: tuple[int, Condition, np.random.SeedSequence, int, float, float]):
    k, cond, seq, per, spacing, limit = job
    network = load_scenario(cond.scenario)
    t0 = time.perf_counter()
    tables = condition_tables(network, cond, "milp", seq, per)
    spaced = None
    if cond.capacity is not None:
        options = StrategicOptions(
            capacity=cond.capacity, min_spacing_s=spacing, time_limit_s=limit
        )
        spaced = make_planner("milp", options)
    rows = []
    for t, episode in enumerate(tables):
        s = episode.schedule
        release = np.asarray(episode.release_s, dtype=float)
        status, gap = "separation", 0.0
        if spaced is not None:
            plan = spaced(s, network)
            new = np.asarray(plan.release_s, dtype=float)
            status = str(plan.info.get("status", ""))
            gap = float(plan.info.get("gap", 0.0))
        else:
            new = release
        rows.append(
            pd.DataFrame(
                {
                    "condition": k,
                    "table": t,
                    "flight": np.arange(len(release)),
                    "route": np.asarray(s.route),
                    "cruise_mps": np.asarray(s.cruise_speed_mps, dtype=float),
                    "scheduled_s": np.asarray(s.scheduled_departure_s, dtype=float),
                    "release_s": release,
                    "spaced_release_s": new,
                    "status": status,
                    "gap": gap,
                }
            )
        )
    print(k, cond.name, f"{time.perf_counter() - t0:.1f}s", flush=True)
    return pd.concat(rows)


def main() -> None:
    config, per, root = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
    spacing, limit, out = float(sys.argv[4]), float(sys.argv[5]), Path(sys.argv[6])
    cfg = TrainConfig.from_json(json.loads(config.read_text(encoding="utf-8"))["train"])
    mix = cfg.mixture or ()
    seqs = np.random.SeedSequence(root).spawn(len(mix))
    jobs = [(k, c, q, per, spacing, limit) for k, (c, q) in enumerate(zip(mix, seqs, strict=True))]
    parts = in_table_workers(plan_condition, jobs, 2)
    pd.concat(parts).to_csv(out, index=False, float_format="%.6f")


if __name__ == "__main__":
    main()

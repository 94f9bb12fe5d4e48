"""When the paper's window DCB makes flights pass its resources (not registered: written after
``PREREGISTERED-step.md`` found two flights timed through N_2 at one instant).

    python passages.py OUT.csv [TABLES]

For ``icm-paper-v1`` at high demand, without DCB and with DCB at C = 1, 3, 5, 7, 9, 11 by the
MILP and by the online heuristic, TABLES tables each (default 30; root seed 95000, one child per
condition as ``mixture_tables`` draws them). Each flight's nominal passage of N_1 and N_2 is its
release plus the resource's distance along its route over its cruise speed. One row per
(method, capacity): flights, the share released later than scheduled (by DCB or by the
departure separation Δ), the share of passages
within 0.01 s after a multiple of the 200-s window, and the pairs of flights per table passing
the same resource less than 1 s apart.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from deconflict.airspace.scenarios import load_scenario
from deconflict.rl.mixture import Condition, condition_tables

WINDOW_S = 200.0


def main() -> None:
    out, size = Path(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else 30
    network = load_scenario("icm-paper-v1")
    offsets = network.resource_offsets_m()  # (routes, resources)
    cases = [("none", None)] + [(m, c) for m in ("milp", "heuristic") for c in (1, 3, 5, 7, 9, 11)]
    seqs = np.random.SeedSequence(95000).spawn(len(cases))
    rows = []
    for (method, cap), seq in zip(cases, seqs, strict=True):
        cond = Condition("icm-paper-v1", cap, "high")
        tables = condition_tables(network, cond, "milp" if method == "none" else method, seq, size)
        flights = delayed = starts = passages = close = 0
        for episode in tables:
            s = episode.schedule
            release = np.asarray(episode.release_s)
            speed = np.asarray(s.cruise_speed_mps)
            flights += len(release)
            delayed += int((release > np.asarray(s.scheduled_departure_s) + 1e-9).sum())
            for j in range(len(network.resource_ids)):
                off = offsets[np.asarray(s.route), j]
                at = (release + off / speed)[np.isfinite(off)]
                passages += len(at)
                starts += int((np.mod(at, WINDOW_S) < 0.01).sum())
                gaps = np.abs(at[:, None] - at[None, :])[np.triu_indices(len(at), 1)]
                close += int((gaps < 1.0).sum())
        rows.append({
            "method": method, "capacity": "none" if cap is None else cap, "tables": size,
            "flights": flights, "delayed_share": delayed / flights,
            "window_start_share": starts / passages, "pairs_within_1s_per_table": close / size,
        })
        print(rows[-1], flush=True)
    pd.DataFrame(rows).to_csv(out, index=False, float_format="%.6g")


if __name__ == "__main__":
    main()

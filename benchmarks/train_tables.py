"""A mixture's training tables planned in one process and in two, in the same run.

``train --mixture`` builds its pool before the first update: every table of a condition with
DCB is planned by the MILP (``marl-wide``'s pool: 400 of its 540 tables). Each condition
draws from its own seed, so a pool of at least ``PARALLEL_TABLES`` planned tables is built
in two worker processes. This times both ways on the same pool and checks that the tables
are identical.

    .venv/bin/python benchmarks/train_tables.py                         # marl-wide's pool
    .venv/bin/python benchmarks/train_tables.py --per 4 --mixture FILE
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from deconflict.airspace import load_scenario  # noqa: E402
from deconflict.airspace.union import side_by_side  # noqa: E402
from deconflict.rl.mixture import load_mixture, mixture_scenarios, mixture_tables  # noqa: E402

WIDE = Path(__file__).parents[1] / "docs/data/recorded/wide-mixture/wide.toml"
FIELDS = ("flight_id", "route", "scheduled_departure_s", "cruise_speed_mps")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mixture", type=Path, default=WIDE, help="mixture file (marl-wide's)")
    ap.add_argument("--per", type=int, default=20, help="tables per condition (the pool's 20)")
    ap.add_argument("--dcb-method", default="milp", choices=("milp", "heuristic"))
    ap.add_argument("--seed", type=int, default=0, help="root seed (the pool's 0)")
    args = ap.parse_args()
    conditions = load_mixture(args.mixture, load_scenario)
    union = side_by_side([load_scenario(name) for name in mixture_scenarios(conditions)])
    planned = args.per * sum(c.capacity is not None for c in conditions)
    print(f"{len(conditions)} conditions x {args.per} tables, {planned} planned by DCB")
    times, tables = {}, {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        tables[workers] = mixture_tables(
            union, conditions, args.dcb_method, args.seed, args.per, workers
        )
        times[workers] = time.perf_counter() - t0
    same = all(
        np.array_equal(a.release_s, b.release_s)
        and all(np.array_equal(getattr(a.schedule, f), getattr(b.schedule, f)) for f in FIELDS)
        for a, b in zip(tables[1], tables[2], strict=True)
    )
    print(f"1 process    {times[1]:6.1f} s (x1.00)")
    ratio = times[1] / times[2]
    print(f"2 processes  {times[2]:6.1f} s (x{ratio:.2f}, the workers' start-up included)")
    print(f"identical tables: {same}")
    if not same:
        raise SystemExit("the two pools differ")


if __name__ == "__main__":
    main()

"""Conflict-free planning: solve times of the optimal and the first-come planners, against the
window MILP on the same schedules in the same run.

Demand is ``icm-paper-v1``-style: beta generator, λ = 30 s per route (``--interval``),
n / 3 flights per route. For every size it prints, per seed: the optimal conflict-free
plan's wall time, status and gap (against its proven bound) at the time limit; the
first-come plan's wall time and mean delay; and the window MILP's (C = 7) wall time on the
same schedule, the baseline. Issue 12's goals: 30 flights proven optimal in < 1 s; 300
flights within 1 % in < 60 s; first come, first served for 10,000 flights in < 5 s.

    .venv/bin/python benchmarks/conflict_free.py                      # the issue's three rows
    .venv/bin/python benchmarks/conflict_free.py --sizes 30 --seeds 5 --distance 500
    .venv/bin/python benchmarks/conflict_free.py --csv docs/data/benchmarks/conflict_free.csv
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from deconflict.airspace import load_scenario  # noqa: E402
from deconflict.demand import generate_schedule  # noqa: E402
from deconflict.strategic import StrategicOptions, build_problem  # noqa: E402
from deconflict.strategic.conflictfree import (  # noqa: E402
    first_come_releases,
    solve_conflict_free_milp,
    verify_conflict_free,
)
from deconflict.strategic.milp import solve_milp  # noqa: E402
from deconflict.strategic.pairs import Trajectories  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="icm-paper-v1")
    ap.add_argument("--sizes", type=int, nargs="+", default=[30, 300, 10_000])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--interval", type=float, default=30.0, help="λ per route [s]")
    ap.add_argument("--distance", type=float, default=150.0, help="D [m]")
    ap.add_argument("--time-limit", type=float, default=60.0, help="optimal plan limit [s]")
    ap.add_argument("--gap", type=float, default=None, help="MILP gap (default 0 to 30, 1 %%)")
    ap.add_argument("--optimal-up-to", type=int, default=300, help="largest n solved optimally")
    ap.add_argument("--csv", default=None, help="also write the rows here")
    args = ap.parse_args()
    net = load_scenario(args.scenario)
    rows = []
    for n in args.sizes:
        for seed in range(args.seeds):
            schedule = generate_schedule(
                net,
                np.random.default_rng(seed),
                interval_s=args.interval,
                flights_per_route=max(1, n // len(net.routes)),
            )
            traj = Trajectories.of(schedule, net)
            s = traj.scheduled_s
            t0 = time.perf_counter()
            fcfs = first_come_releases(traj, args.distance)
            fcfs_s = time.perf_counter() - t0
            verify_conflict_free(traj, fcfs, args.distance)
            row = {
                "flights": len(traj),
                "seed": seed,
                "distance_m": args.distance,
                "fcfs_s": fcfs_s,
                "fcfs_delay_s": float(np.mean(fcfs - s)),
            }
            if len(traj) <= args.optimal_up_to:
                gap = args.gap if args.gap is not None else (0.0 if len(traj) <= 30 else 0.01)
                t0 = time.perf_counter()
                release, info = solve_conflict_free_milp(
                    traj, args.distance, time_limit_s=args.time_limit, mip_gap=gap
                )
                row["optimal_s"] = time.perf_counter() - t0
                verify_conflict_free(traj, release, args.distance)
                row["optimal_status"] = info["status"]
                row["optimal_gap"] = float(info["gap"])
                row["optimal_delay_s"] = float(np.mean(release - s))
                problem = build_problem(schedule, net, StrategicOptions(capacity=7))
                t0 = time.perf_counter()
                solve_milp(problem, StrategicOptions(capacity=7, time_limit_s=args.time_limit))
                row["window_milp_s"] = time.perf_counter() - t0
            rows.append(row)
            print(
                "  ".join(
                    f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()
                ),
                flush=True,
            )
    table = pd.DataFrame(rows)
    summary = table.groupby("flights").agg(
        {c: "max" if c.endswith("_s") else "first" for c in table.columns if c != "flights"}
    )
    print("\nworst over seeds:\n" + summary.to_string())
    if args.csv:
        table.to_csv(args.csv, index=False, float_format="%.6g")


if __name__ == "__main__":
    main()

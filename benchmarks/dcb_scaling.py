"""DCB scaling: MILP solve time and gap, heuristic gap, for 30 to 1000 flights and C = 1..11.

Demand is ``icm-paper-v1``-style (beta generator, λ = 30 s per route, n / 3 flights per
route) on the chosen scenario. For every size and capacity it prints the MILP's
wall time, status and optimality gap (against its proven lower bound), and the
heuristic's gap against the same bound (an upper bound on the heuristic's true gap;
the true gap when the MILP is optimal). For 30 flights a straightforward
step-indicator model (continuous release, one binary per flight, resource and
window boundary, no candidate structure) is timed in the same run as the baseline.

    .venv/bin/python benchmarks/dcb_scaling.py                       # everything (long)
    .venv/bin/python benchmarks/dcb_scaling.py --sizes 30 90 --capacities 1 4 7
    .venv/bin/python benchmarks/dcb_scaling.py --sizes 1000 --time-limit 60
"""

from __future__ import annotations

import argparse
import math
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from deconflict.airspace import Network, load_scenario  # noqa: E402
from deconflict.demand import generate_schedule  # noqa: E402
from deconflict.strategic import DCBProblem, StrategicOptions, build_problem  # noqa: E402
from deconflict.strategic.heuristic import heuristic_releases  # noqa: E402
from deconflict.strategic.highs import MilpModel, solve_model  # noqa: E402
from deconflict.strategic.milp import solve_milp  # noqa: E402
from deconflict.strategic.ranges import proven_ranges  # noqa: E402
from deconflict.strategic.verify import verify_plan  # noqa: E402


def instance(net: Network, flights: int, capacity: int, seed: int) -> DCBProblem:
    sched = generate_schedule(
        net,
        np.random.default_rng(seed),
        interval_s=30.0,
        flights_per_route=max(1, flights // len(net.routes)),
    )
    return build_problem(sched, net, StrategicOptions(capacity=capacity))


def baseline_seconds(p: DCBProblem, limit_s: float) -> tuple[float, str]:
    """Time of the straightforward step-indicator MILP (same proven window ranges)."""
    ranges = proven_ranges(p, heuristic_releases(p))
    w, n = p.window_s, len(p)
    cost, lower, upper, integer = [1.0] * n, list(ranges.release_lo_s), [math.inf] * n, [False] * n
    rows: list[tuple[dict[int, float], float, float]] = []
    col: dict[tuple[int, int, int], int] = {}
    for f, j in zip(*np.nonzero(p.passes), strict=True):
        lo, hi, eta = int(ranges.lo[f, j]), int(ranges.hi[f, j]), float(p.eta_s[f, j])
        for k in range(lo + 1, hi + 1):
            col[(f, j, k)] = len(cost)
            cost.append(0.0)
            lower.append(0.0)
            upper.append(1.0)
            integer.append(True)
        steps = {col[(f, j, k)]: -w for k in range(lo + 1, hi + 1)}
        rows.append(({int(f): 1.0, **steps}, lo * w - eta, math.inf))  # a ≥ n W
        rows.append(({int(f): 1.0, **steps}, -math.inf, (lo + 1) * w - eta - 1e-3))  # a < (n+1) W
        for k in range(lo + 1, hi):
            rows.append(({col[(f, j, k + 1)]: 1.0, col[(f, j, k)]: -1.0}, -math.inf, 0.0))
    for seq in p.sequences:
        for a, c in zip(seq[:-1], seq[1:], strict=True):
            rows.append(({int(c): 1.0, int(a): -1.0}, p.separation_s, math.inf))
    for j in range(len(p.resource_ids)):
        by_k: dict[int, dict[int, float]] = {}
        const: dict[int, float] = {}
        for f in np.flatnonzero(p.passes[:, j]):
            lo, hi = int(ranges.lo[f, j]), int(ranges.hi[f, j])
            for k in range(lo, hi + 1):  # occupancy z_k − z_{k+1}, z_lo ≡ 1, z_{hi+1} ≡ 0
                terms = by_k.setdefault(k, {})
                if k == lo:
                    const[k] = const.get(k, 0.0) + 1.0
                else:
                    terms[col[(f, j, k)]] = terms.get(col[(f, j, k)], 0.0) + 1.0
                if k < hi:
                    terms[col[(f, j, k + 1)]] = terms.get(col[(f, j, k + 1)], 0.0) - 1.0
        for k, terms in by_k.items():
            if terms:
                rows.append((terms, -math.inf, float(p.capacity[j]) - const.get(k, 0.0)))
    model = MilpModel.from_rows(cost, lower, upper, integer, rows, -float(p.scheduled_s.sum()))
    t0 = time.perf_counter()
    res = solve_model(model, time_limit_s=limit_s)
    return time.perf_counter() - t0, res.status


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="icm-paper-v1")
    ap.add_argument("--sizes", type=int, nargs="+", default=[30, 90, 300, 1000])
    ap.add_argument("--capacities", type=int, nargs="+", default=list(range(1, 12)))
    ap.add_argument("--seeds", type=int, default=5, help="instances per cell for 30 flights")
    ap.add_argument("--time-limit", type=float, default=60.0, help="MILP limit above 30 flights")
    ap.add_argument("--baseline-limit", type=float, default=60.0)
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args()
    net = load_scenario(args.scenario)
    print(f"{net.name}: beta demand, λ = 30 s per route; times are wall seconds on this machine")
    print("| flights | C | MILP time s | status | MILP gap | heuristic gap | baseline s |")
    print("|---|---|---|---|---|---|---|")
    for flights in args.sizes:
        seeds = range(args.seeds) if flights <= 30 else range(1)
        limit = None if flights <= 30 else args.time_limit
        for capacity in args.capacities:
            times, gaps, hgaps, statuses, base = [], [], [], set(), []
            for seed in seeds:
                p = instance(net, flights, capacity, seed)
                release, info = solve_milp(
                    p, StrategicOptions(capacity=capacity, time_limit_s=limit)
                )
                verify_plan(p, release, "milp")
                lower = float(info["lower_bound_s"])
                heur = p.total_delay_s(heuristic_releases(p))
                times.append(float(info["solve_time_s"]))
                gaps.append(float(info["gap"]))
                hgaps.append((heur - lower) / heur if heur > 0 else 0.0)
                statuses.add(str(info["status"]))
                if flights <= 30 and not args.no_baseline:
                    base.append(baseline_seconds(p, args.baseline_limit)[0])
            bl = f"{min(base):.2f}–{max(base):.2f}" if base else "–"
            print(
                f"| {flights} | {capacity} | {max(times):.2f} | {'/'.join(sorted(statuses))} | "
                f"{100 * max(gaps):.3f} % | {100 * max(hgaps):.2f} % | {bl} |",
                flush=True,
            )


if __name__ == "__main__":
    main()

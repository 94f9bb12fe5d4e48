"""Simulator throughput: airborne aircraft-steps per second, and the 200-run P(MAC|NMAC) study.

Prints, for batches of 1, 64 and 1024 episodes of ``icm-paper-v1`` at high
demand (1 s step, exact separation on), the aircraft-steps per second, and the
ratio against a baseline measured in the same run: a BlueSky-style stepper
(one episode at a time, numpy state arrays, a dense n × n distance matrix
sampled once per step — no exact in-step separation). Then times the 200-run
unmitigated Monte Carlo that estimates P(MAC|NMAC).

    .venv/bin/python benchmarks/sim_throughput.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from deconflict.airspace import Network, load_scenario  # noqa: E402
from deconflict.experiments.montecarlo import (  # noqa: E402
    DemandSpec,
    MonteCarloSpec,
    build_episode,
    episode_seeds,
    run_monte_carlo,
)
from deconflict.metrics import estimate_p_mac_given_nmac  # noqa: E402
from deconflict.sim import Episode, RouteTable, Simulator  # noqa: E402


def episodes(net: Network, n: int, seed: int = 0) -> list[Episode]:
    spec = MonteCarloSpec(network=net, demand=DemandSpec(interval_s=30.0), runs=n, seed=seed)
    return [build_episode(spec, s) for s in episode_seeds(seed, n)]


def ours(net: Network, eps: list[Episode], repeat: int) -> float:
    sim = Simulator(net)
    sim.run(eps[:1])  # compile / load the numba cache outside the timing
    best = np.inf
    steps = 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = sim.run(eps)
        best = min(best, time.perf_counter() - t0)
        steps = res.airborne_steps
    return steps / best


def baseline(net: Network, eps: list[Episode]) -> float:
    """BlueSky-style: one episode at a time, dense sampled distance matrix every step."""
    routes = RouteTable.from_network(net)
    steps, t0 = 0, time.perf_counter()
    for ep in eps:
        route = ep.schedule.route
        v = ep.schedule.cruise_speed_mps
        release = ep.release_s
        length = routes.length_m[route]
        s = np.zeros(len(route))
        t = 0.0
        done = np.zeros(len(route), dtype=bool)
        while not done.all():
            air = (release <= t) & ~done
            s = np.where(air, s + v, s)
            done |= s >= length
            air &= ~done
            xy = routes.position(route, np.minimum(s, length))
            d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
            both = air[:, None] & air[None, :]
            _ = np.count_nonzero((d < 500.0) & both), np.count_nonzero((d < 150.0) & both)
            steps += int(air.sum())
            t += 1.0
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller batches, one repeat")
    args = parser.parse_args()
    net = load_scenario("icm-paper-v1")
    batches = (1, 64, 256) if args.quick else (1, 64, 1024)
    eps = episodes(net, max(batches))
    base = baseline(net, eps[:64])
    print(
        f"baseline (BlueSky-style, sampled, one episode at a time): "
        f"{base / 1e6:.3f} M aircraft-steps/s"
    )
    print(f"{'batch':>6} {'M aircraft-steps/s':>20} {'x baseline':>11}")
    for b in batches:
        rate = ours(net, eps[:b], repeat=1 if args.quick else 3)
        print(f"{b:>6} {rate / 1e6:>20.3f} {rate / base:>11.1f}")
    runs = 50 if args.quick else 200
    spec = MonteCarloSpec(network=net, demand=DemandSpec(interval_s=30.0), runs=runs, seed=0)
    run_monte_carlo(MonteCarloSpec(network=net, runs=2, seed=1))  # warm-up
    t0 = time.perf_counter()
    result = run_monte_carlo(spec)
    wall = time.perf_counter() - t0
    p = estimate_p_mac_given_nmac(result.episodes)
    fh = result.episodes["flight_hours"].sum()
    print(
        f"{runs}-run unmitigated Monte Carlo (high demand): {wall:.2f} s wall, "
        f"{fh:.0f} flight hours, P(MAC|NMAC) per encounter = {p:.4g} "
        f"({result.episodes['mac_encounters'].sum()} MAC encounters / "
        f"{result.episodes['nmac_encounters'].sum()} NMAC encounters)"
    )


if __name__ == "__main__":
    main()

"""City scale: simulator throughput and memory with 10 to 10,000 aircraft airborne at once.

Traffic on ``dfw-city-v1``: flights on uniformly drawn routes, departures uniform over a
window, so that about the target number is airborne once the first flights arrive (1 s step,
exact separation on, no intervention; aircraft fly on through a MAC so that the density
holds). Prints, in one run:

1. aircraft-steps per second [M/s] of the sparse kernels (grid broad phase, pair state for
   open encounters, reused slots) and of the dense all-pairs kernels (``pairs="dense"``, the
   kernel before issue 13) for 10 / 100 / 1,000 / 10,000 airborne, with their ratio; the
   dense kernel is skipped where its pair state alone would exceed ``--dense-limit-gib``;
2. ``icm-paper-v1`` at batch 64 with the dense, sparse and automatic kernels;
3. peak RSS (``VmHWM`` of a fresh subprocess: simulation, then flight and event tables; also
   the peak before the tables) of 3,000 flights with the dense kernel (the issue's baseline)
   and the sparse one, of a 10,000-flight city episode, and of the largest demand asked for
   (``--rss-flights``, default 1,000,000 over 24 h).

Times are CPU seconds of this process (``time.process_time``), best of ``--repeat``: the
benchmark machine's 2 cores are shared, and wall time there measures the neighbours.

    .venv/bin/python benchmarks/city_scale.py [--quick] [--csv-dir docs/data/benchmarks]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from deconflict.airspace import Network, load_scenario  # noqa: E402
from deconflict.demand import Schedule  # noqa: E402
from deconflict.sim import Episode, SimConfig, Simulator  # noqa: E402
from deconflict.sim.separation import pair_memory_bytes  # noqa: E402


def city_episode(net: Network, flights: int, window_s: float, seed: int = 0) -> Episode:
    """``flights`` on uniformly drawn routes, departing uniformly over ``window_s`` [s]."""
    rng = np.random.default_rng(seed)
    route = rng.integers(0, len(net.routes), flights)
    depart = np.sort(np.round(rng.uniform(0.0, window_s, flights), 3))
    speed = rng.choice(np.asarray(net.aircraft.cruise_speeds_mps), flights)
    ids = np.array([f"C{k:07d}" for k in range(flights)], dtype=object)
    schedule = Schedule(ids, route, depart, speed)
    return Episode(schedule, depart.copy())


def nominal_airborne(net: Network, ep: Episode, window_s: float) -> float:
    """Mean flights in the air over [0, window_s] if all fly their cruise speed [-]."""
    length = np.array([r.length_m for r in net.routes])[ep.schedule.route]
    start = ep.release_s
    end = np.minimum(start + length / ep.schedule.cruise_speed_mps, window_s)
    return float(np.sum(np.maximum(end - start, 0.0)) / window_s)


def flights_for(net: Network, airborne: int, window_s: float) -> int:
    """Flights departing uniformly over ``window_s`` [s] that keep ``airborne`` in the air
    on average over the window (nominal flights, ramp-up included), by one rescaling of a
    first guess."""
    guess = max(2, 10 * airborne)
    mean = nominal_airborne(net, city_episode(net, guess, window_s), window_s)
    return max(2, round(guess * airborne / mean))


def rate(sim: Simulator, episodes: list[Episode], repeat: int) -> tuple[float, object]:
    """(aircraft-steps per CPU second, last result)."""
    best, res = np.inf, None
    for _ in range(repeat):
        t0 = time.process_time()
        res = sim.run(episodes)
        best = min(best, time.process_time() - t0)
    return res.airborne_steps / best, res  # type: ignore[union-attr]


def throughput(net: Network, args: argparse.Namespace) -> list[dict[str, object]]:
    rows = []
    window = args.window_s
    # Cut at the window's end; aircraft fly on through a MAC, so that the density (and the
    # exact separation work) stays what was asked for rather than thinning by collisions.
    cfg = SimConfig(max_duration_s=window, on_mac="continue")
    for target in args.airborne:
        ep = city_episode(net, flights_for(net, target, window), window)
        n = len(ep.schedule)
        sparse = Simulator(net, cfg, pairs="sparse")
        sparse.run([city_episode(net, 60, 300.0)])  # load the kernels outside the timing
        r_sparse, res = rate(sparse, [ep], args.repeat)
        mean_air = res.airborne_steps / res.steps  # type: ignore[attr-defined]
        dense_gib = pair_memory_bytes(1, n, 3) / 2**30
        r_dense = np.nan
        if dense_gib <= args.dense_limit_gib:
            dense = Simulator(net, cfg, pairs="dense")
            dense.run([city_episode(net, 60, 300.0)])
            r_dense, _ = rate(dense, [ep], 1)
        rows.append(
            {
                "target airborne": target,
                "mean airborne": round(mean_air),
                "peak airborne": res.slots,  # type: ignore[attr-defined]
                "flights": n,
                "events": len(res.events["episode"]),  # type: ignore[attr-defined]
                "sparse M/s": round(r_sparse / 1e6, 3),
                "dense M/s": round(r_dense / 1e6, 3) if np.isfinite(r_dense) else "",
                "sparse / dense": round(r_sparse / r_dense, 2) if np.isfinite(r_dense) else "",
                "dense pair state GiB": round(dense_gib, 3),
            }
        )
        print(rows[-1], flush=True)
    return rows


def icm_batch(repeat: int) -> list[dict[str, object]]:
    from deconflict.experiments.montecarlo import (
        DemandSpec,
        MonteCarloSpec,
        build_episode,
        episode_seeds,
    )

    net = load_scenario("icm-paper-v1")
    spec = MonteCarloSpec(network=net, demand=DemandSpec(interval_s=30.0), runs=64, seed=0)
    eps = [build_episode(spec, s) for s in episode_seeds(0, 64)]
    rates = {}
    for pairs in ("dense", "sparse", "auto", "dense"):  # dense twice: drift of the machine
        sim = Simulator(net, pairs=pairs)
        sim.run(eps[:2])
        r, _ = rate(sim, eps, repeat)
        rates.setdefault(pairs, []).append(r)
    dense = max(rates["dense"])
    rows = [
        {
            "kernel": k,
            "M aircraft-steps/s": round(max(v) / 1e6, 3),
            "x dense": round(max(v) / dense, 2),
        }
        for k, v in rates.items()
    ]
    for row in rows:
        print(row, flush=True)
    return rows


def child(flights: int, window_s: float, pairs: str) -> None:
    """Simulate one city episode and build its tables; print peak RSS [MiB] and timings."""
    from deconflict.metrics.tables import event_table, flight_table

    net = load_scenario("dfw-city-v1")
    ep = city_episode(net, flights, window_s)
    t0 = time.perf_counter()
    cfg = SimConfig(max_duration_s=window_s + 7200.0)  # every flight lands: no cut
    res = Simulator(net, cfg, pairs=pairs).run([ep])
    sim_s = time.perf_counter() - t0
    rss_sim = peak_rss_mib()
    ft = flight_table(res, net)
    et = event_table(res)
    rss = peak_rss_mib()
    landed = int(ft["arrived"].sum() + ft["collided"].sum())
    print(
        f"{rss:.0f} {rss_sim:.0f} {sim_s:.1f} {res.airborne_steps} {res.slots} {landed} {len(et)}",
        flush=True,
    )


def peak_rss_mib() -> float:
    """Peak resident memory of this process [MiB]: ``VmHWM`` (reset at exec, unlike
    ``getrusage``'s ``ru_maxrss``, which a child started by fork inherits from its parent),
    else ``ru_maxrss``."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def rss(flights: int, window_s: float, pairs: str, timeout_s: float) -> dict[str, object]:
    cmd = [sys.executable, __file__, "--child", str(flights), str(window_s), pairs]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, check=True)
    except subprocess.TimeoutExpired:
        return {"flights": flights, "kernel": pairs, "peak RSS MiB": f"> {timeout_s:.0f} s"}
    mib, mib_sim, sim_s, steps, slots, landed, n_ev = out.stdout.split()
    row = {
        "flights": flights,
        "window h": round(window_s / 3600, 2),
        "kernel": pairs,
        "peak RSS MiB": float(mib),
        "peak RSS before tables MiB": float(mib_sim),
        "simulation s": float(sim_s),
        "aircraft-steps": int(steps),
        "peak airborne": int(slots),
        "flights landed or collided": int(landed),
        "events": int(n_ev),
    }
    print(row, flush=True)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 / 100 / 1,000 only, 1 repeat")
    parser.add_argument("--airborne", type=int, nargs="+", default=[10, 100, 1000, 10000])
    parser.add_argument("--window-s", type=float, default=2400.0)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--dense-limit-gib", type=float, default=2.0)
    parser.add_argument("--rss-flights", type=int, default=1_000_000)
    parser.add_argument("--rss-window-h", type=float, default=24.0)
    parser.add_argument("--rss-timeout-s", type=float, default=1800.0)
    parser.add_argument("--skip-rss", action="store_true")
    parser.add_argument("--only-rss", action="store_true")
    parser.add_argument("--csv-dir", help="write city_scale_{throughput,icm,rss}.csv here")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(int(args.child[0]), float(args.child[1]), args.child[2])
        return
    if args.quick:
        args.airborne, args.repeat = [10, 100, 1000], 1
    if args.csv_dir:  # before the work: a missing folder must not lose a long run's tables
        os.makedirs(args.csv_dir, exist_ok=True)
    net = load_scenario("dfw-city-v1")
    tables = {}
    if not args.only_rss:
        tables = {"throughput": throughput(net, args), "icm": icm_batch(args.repeat)}
    if not args.skip_rss:
        tables["rss"] = [
            rss(3_000, 3 * 3600.0, "dense", args.rss_timeout_s),
            rss(3_000, 3 * 3600.0, "sparse", args.rss_timeout_s),
            rss(10_000, 3 * 3600.0, "sparse", args.rss_timeout_s),
            rss(args.rss_flights, args.rss_window_h * 3600, "sparse", args.rss_timeout_s),
        ]
    if args.csv_dir:
        import pandas as pd

        for name, rows in tables.items():
            path = os.path.join(args.csv_dir, f"city_scale_{name}.csv")
            pd.DataFrame(rows).to_csv(path, index=False)


if __name__ == "__main__":
    main()

"""Small DCB instances and an exhaustive-search oracle for the strategic tests."""

from __future__ import annotations

import math

import numpy as np

from deconflict.airspace import Network, load_scenario
from deconflict.demand import Schedule
from deconflict.strategic import DCBProblem, StrategicOptions, build_problem, window_index

NET = load_scenario("icm-paper-v1")


def schedule(
    routes: list[str],
    departures_s: list[float],
    speeds_kt: list[float] | None = None,
    network: Network = NET,
) -> Schedule:
    """A schedule on ``network`` (cruise 70 kt unless given), sorted like a demand file."""
    n = len(routes)
    speeds = np.full(n, 70.0) if speeds_kt is None else np.asarray(speeds_kt, dtype=float)
    return Schedule(
        np.array([f"F{k}" for k in range(n)], dtype=object),
        np.array([network.route_index[r] for r in routes]),
        np.asarray(departures_s, dtype=float),
        speeds * 0.514444,
    ).sorted()


def problem(
    routes: list[str],
    departures_s: list[float],
    speeds_kt: list[float] | None = None,
    **options: object,
) -> DCBProblem:
    """The DCB instance of :func:`schedule` on icm-paper-v1 with ``StrategicOptions(**options)``."""
    return build_problem(
        schedule(routes, departures_s, speeds_kt), NET, StrategicOptions(**options)
    )  # type: ignore[arg-type]


def brute_force_optimum(p: DCBProblem) -> float:
    """Least total delay by exhaustive search [s].

    In some optimal plan every release is as early as its predecessor and schedule allow, or
    a window start kW − T_{f,p} later than that (move any other release earlier without
    changing a window). Depth-first over those choices, origin by origin, with capacity
    checked as flights are placed and the search cut where the delay already exceeds the best.
    Every instant a flight waits is blocked by a full window somewhere, and each full
    window blocks at most W + (spread of T) < 2W, so 2 Σ_p (⌊N_p / C_p⌋ + 1) windows suffice.
    """
    w, delta = p.window_s, p.separation_s
    n_windows = 2 * sum(
        int(p.passes[:, j].sum()) // int(p.capacity[j]) + 1 for j in range(len(p.resource_ids))
    )
    order = [int(f) for seq in p.sequences for f in seq]
    first_of_origin = {int(seq[0]) for seq in p.sequences}
    counts: dict[tuple[int, int], int] = {}
    best = [math.inf]
    floor = p.earliest_s - p.scheduled_s

    def options(f: int, base: float) -> list[float]:
        out = {base}
        for j in np.flatnonzero(p.passes[f]):
            eta = float(p.eta_s[f, j])
            k0 = int(window_index(base + eta, w))
            out.update((k0 + m) * w - eta for m in range(1, n_windows + 1))
        return sorted(out)

    def place(i: int, prev: float, cost: float) -> None:
        if cost + float(np.sum(floor[order[i:]])) >= best[0] - 1e-9:
            return
        if i == len(order):
            best[0] = cost
            return
        f = order[i]
        start = -math.inf if f in first_of_origin else prev + delta
        for r in options(f, max(float(p.scheduled_s[f]), start)):
            keys = [
                (int(j), int(window_index(r + p.eta_s[f, j], w)))
                for j in np.flatnonzero(p.passes[f])
            ]
            if any(counts.get(k, 0) >= p.capacity[k[0]] for k in keys):
                continue
            for k in keys:
                counts[k] = counts.get(k, 0) + 1
            place(i + 1, r, cost + r - float(p.scheduled_s[f]))
            for k in keys:
                counts[k] -= 1

    place(0, -math.inf, 0.0)
    return best[0]

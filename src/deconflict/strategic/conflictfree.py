"""Conflict-free plans: release times that keep every pair of nominal trajectories D apart.

This is strategic deconfliction in the UTM sense: a flight is accepted only if its nominal
4-D trajectory (cruise speed from its release) keeps separation from every accepted flight,
at merges, crossings and overtakes alike. The forbidden release offsets of each pair come
exactly from the route geometry (:mod:`.pairs`). Two planners use them:

- **online, first come first served** (:class:`ConflictFreeBook`): ``admit(flight, now)`` books
  the earliest release at or after max(S_f, now) that lies outside every forbidden interval
  of the flights already booked. The offline plan admits flights in scheduled order.
- **optimal** (:func:`solve_conflict_free_milp`): minimum total ground delay, HiGHS MILPs.
  Release times are continuous; each pair whose offset range meets a forbidden interval gets
  one binary per allowed piece of its offset axis (one binary for the common case of a single
  interval: "before it or after it"), with big-M rows whose M is the pair's own offset reach.
  Pairs enter lazily (constraint generation). The first-come plan gives the MILP its start
  and a valid horizon: no flight of an optimal plan is delayed by more than the whole
  first-come plan's total delay. Two flights with the same route and cruise speed keep their
  scheduled order (an exchange argument: swapping twins changes nothing), which removes their
  binaries. The horizon is the weakness of the model: M is hundreds of
  seconds against forbidden intervals of seconds, so the LP bound is weak and proofs are
  slow; the plan returned at the time limit states its gap.

Every plan passes :func:`verify_conflict_free`, an independent exact check (closest approach
of linear motion on every leg pair of every pair that is airborne together).
"""

from __future__ import annotations

import bisect
import math
import time

import numpy as np

from deconflict.strategic.pairs import (
    Buffer,
    Trajectories,
    leg_pair_offsets,
    min_distances,
    overlapping_pairs,
)
from deconflict.strategic.verify import RELEASE_TOLERANCE_S, PlanError

MAX_CLASSES = 400
"""Most (route, cruise speed) classes whose pair offsets the first-come book tabulates."""
SEARCH_WINDOW_S = 600.0
"""Stretch of release times that the first-come book searches at once [s]."""
MARGIN_S = 1e-3
"""Every forbidden interval is widened by this much on each side [s], so that a release on an
interval's end keeps a distance of D plus a hair, not D minus float round-off."""
FULL_MODEL_PAIRS = 2000
"""Up to this many constrained pairs the optimal plan's MILP holds them all from the start
(30 flights: ≤ 435); beyond, pairs are added lazily (measured in benchmarks/conflict_free.py)."""
DISTANCE_TOLERANCE_M = 1e-6
"""Shortfall below D that the verifier forgives [m] (round-off; the margin gives ~0.03 m)."""


def _earliest(t0: float, lo: np.ndarray, hi: np.ndarray) -> float:
    """The least r ≥ t0 in no open interval (lo_k, hi_k)."""
    keep = hi > t0
    if not np.any(keep):
        return t0
    lo, hi = lo[keep], hi[keep]
    order = np.argsort(lo, kind="stable")
    lo, hi = lo[order], hi[order]
    reach = np.maximum(t0, np.concatenate(([-math.inf], np.maximum.accumulate(hi)[:-1])))
    free = np.flatnonzero(lo >= reach)  # the first interval that starts beyond the reach
    return float(reach[free[0]]) if free.size else float(max(t0, hi.max()))


class ConflictFreeBook:
    """Online first-come-first-served conflict-free booking of one schedule's flights.

    Booked releases are kept sorted, and a search looks at one window of
    :data:`SEARCH_WINDOW_S` at a time: a release r can only conflict with a flight g released
    in (r − T_g, r + T_f), so the earliest free release inside [r0, r0 + W] needs only the
    flights released in (r0 − T_max, r0 + W + T_f). The cost of an admission follows the
    traffic near it, not the flights of the day.
    """

    def __init__(self, traj: Trajectories, distance_m: float, buffer: Buffer | None = None) -> None:
        self.traj = traj
        self.distance_m = float(distance_m)
        self.buffer = buffer
        """Widening of every forbidden interval (a robust plan); None = the nominal ones."""
        self._reach_s = 0.0 if buffer is None else buffer.max_s
        self.release_s = np.full(len(traj), np.nan)
        self._end = traj.duration_s
        self._max_duration = float(self._end.max()) if len(traj) else 0.0
        self._times: list[float] = []  # booked releases, sorted
        self._flights: list[int] = []  # the flight of each
        # Forbidden offsets depend on (route, speed) alone: with few such classes (the paper's
        # 3 routes × 4 speeds), compute them once per class pair instead of once per booking.
        keys = np.stack([traj.route.astype(float), traj.speed_mps])
        classes, self._class = np.unique(keys, axis=1, return_inverse=True)
        self._table: tuple[np.ndarray, np.ndarray] | None = None
        k = classes.shape[1]
        if 0 < k <= MAX_CLASSES:
            rep = np.array([np.flatnonzero(self._class == c)[0] for c in range(k)])
            a, b = np.repeat(rep, k), np.tile(rep, k)
            lo, hi = leg_pair_offsets(traj, a, b, self.distance_m, buffer)
            self._table = (lo.reshape(k, k, *lo.shape[1:]), hi.reshape(k, k, *hi.shape[1:]))

    def earliest(self, flight: int, now_s: float = -math.inf) -> float:
        """The earliest conflict-free release of ``flight`` at or after max(S_f, now)."""
        t0 = max(float(self.traj.scheduled_s[flight]), now_s)
        own = float(self._end[flight])
        while True:
            first = bisect.bisect_right(self._times, t0 - self._max_duration - self._reach_s)
            last = bisect.bisect_left(self._times, t0 + SEARCH_WINDOW_S + own + self._reach_s)
            if first == last:
                return t0
            others = np.asarray(self._flights[first:last])
            lo, hi = self._offsets(others, flight)
            base = self.release_s[others][:, None, None]
            ok = ~np.isnan(lo)
            r = _earliest(t0, (base + lo)[ok] - MARGIN_S, (base + hi)[ok] + MARGIN_S)
            if r <= t0 + SEARCH_WINDOW_S:
                return r
            t0 += SEARCH_WINDOW_S  # [t0, t0 + W] is taken: look at the next window

    def _offsets(self, others: np.ndarray, flight: int) -> tuple[np.ndarray, np.ndarray]:
        """Forbidden offsets R_flight − R_g for every g of ``others``, per leg pair."""
        if self._table is None:
            return leg_pair_offsets(
                self.traj, others, np.full(others.size, flight), self.distance_m, self.buffer
            )
        ci, cj = self._class[others], self._class[flight]
        return self._table[0][ci, cj], self._table[1][ci, cj]

    def book(self, flight: int, release_s: float) -> None:
        """Record ``flight`` as released at ``release_s``."""
        self.release_s[flight] = release_s
        k = bisect.bisect_right(self._times, release_s)
        self._times.insert(k, release_s)
        self._flights.insert(k, flight)

    def admit(self, flight: int, now_s: float = -math.inf) -> float:
        """Book ``flight`` at its earliest conflict-free release and return it [s]."""
        release = self.earliest(flight, now_s)
        self.book(flight, release)
        return release


def first_come_releases(
    traj: Trajectories,
    distance_m: float,
    order: np.ndarray | None = None,
    buffer: Buffer | None = None,
) -> np.ndarray:
    """Admit every flight at its earliest free release, in ``order`` (default: scheduled
    order, ties by index); with ``buffer``, outside the widened intervals (robust)."""
    book = ConflictFreeBook(traj, distance_m, buffer)
    if order is None:
        order = np.argsort(traj.scheduled_s, kind="stable")
    for f in order:
        book.admit(int(f))
    return book.release_s


def merged_intervals(lo: np.ndarray, hi: np.ndarray) -> list[tuple[float, float]]:
    """The union of open intervals (lo_k, hi_k), NaN ignored, as sorted disjoint intervals."""
    ok = ~np.isnan(lo)
    pairs = sorted(zip(lo[ok].tolist(), hi[ok].tolist(), strict=True))
    out: list[tuple[float, float]] = []
    for a, b in pairs:
        if out and a < out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def verify_conflict_free(traj: Trajectories, release_s: np.ndarray, distance_m: float) -> int:
    """Raise :class:`PlanError` unless ``release_s`` keeps every pair ``distance_m`` apart
    on their nominal trajectories and R ≥ S; return how many pairs were airborne together."""
    release = np.asarray(release_s, dtype=float)
    if release.shape != traj.scheduled_s.shape or not np.all(np.isfinite(release)):
        raise PlanError("conflict-free plan: release times missing or not finite")
    early = np.flatnonzero(release < traj.scheduled_s - RELEASE_TOLERANCE_S)
    if early.size:
        raise PlanError(
            f"conflict-free plan releases {early.size} flights before schedule (first: "
            f"{traj.name(early[0])})"
        )
    i, j = overlapping_pairs(traj, release)
    dist = np.concatenate(
        [
            min_distances(traj, release, i[k : k + 4096], j[k : k + 4096])
            for k in range(0, i.size, 4096)
        ]
        or [np.zeros(0)]
    )
    bad = np.flatnonzero(dist < distance_m - DISTANCE_TOLERANCE_M)
    if bad.size:
        k = bad[np.argmin(dist[bad])]
        raise PlanError(
            f"conflict-free plan: {bad.size} pairs come closer than {distance_m:g} m "
            f"(flights {traj.name(i[k])} and {traj.name(j[k])}: {dist[k]:.3f} m)"
        )
    return int(i.size)


def verify_buffered(
    traj: Trajectories, release_s: np.ndarray, distance_m: float, buffer: Buffer
) -> None:
    """Raise :class:`PlanError` unless every pair's release offset lies outside its widened
    forbidden intervals (a robust plan keeps its buffers, not only D)."""
    release = np.asarray(release_s, dtype=float)
    order = np.argsort(release, kind="stable")
    rel = release[order]
    last = np.searchsorted(rel, rel + traj.duration_s[order] + buffer.max_s, side="right")
    for a in range(len(rel)):
        partners = order[a + 1 : last[a]]
        if not partners.size:
            continue
        i = np.full(partners.size, order[a])
        lo, hi = leg_pair_offsets(traj, i, partners, distance_m, buffer)
        delta = (release[partners] - release[i])[:, None, None]
        inside = (delta > lo + RELEASE_TOLERANCE_S) & (delta < hi - RELEASE_TOLERANCE_S)
        if np.any(inside):
            k = int(np.flatnonzero(inside.any(axis=(1, 2)))[0])
            raise PlanError(
                f"robust conflict-free plan: flights {traj.name(order[a])} and "
                f"{traj.name(partners[k])} are "
                "released inside a buffered forbidden offset"
            )


_Pieces = tuple[int, int, list[tuple[float, float]], float, float]


def _pair_pieces(
    traj: Trajectories, horizon_s: np.ndarray, distance_m: float, buffer: Buffer | None = None
) -> list[_Pieces]:
    """Per pair (i, j) that can conflict within the horizon: the allowed pieces of its offset
    axis δ = R_j − R_i, and δ's range [lo, hi]."""
    s, n = traj.scheduled_s, len(traj)
    latest = s + horizon_s
    # pairs whose windows [S, latest + T] overlap: a sweep over the widened windows
    order = np.argsort(s, kind="stable")
    reach = 0.0 if buffer is None else buffer.max_s
    end = latest[order] + traj.duration_s[order] + reach
    last = np.searchsorted(s[order], end, side="right")
    out = []
    for a in range(n):
        partners = order[a + 1 : last[a]]
        if not partners.size:
            continue
        i = np.full(partners.size, order[a])
        lo, hi = leg_pair_offsets(traj, i, partners, distance_m, buffer)
        twin = (traj.route[partners] == traj.route[i]) & (
            traj.speed_mps[partners] == traj.speed_mps[i]
        )
        for k, j in enumerate(partners.tolist()):
            forbidden = merged_intervals(lo[k].ravel() - MARGIN_S, hi[k].ravel() + MARGIN_S)
            d_lo, d_hi = s[j] - latest[i[0]], latest[j] - s[i[0]]
            if twin[k]:
                # Identical trajectories and S_i ≤ S_j: some optimal plan releases j no earlier
                # than i (swapping two twins' releases keeps the plan feasible and its delay).
                d_lo = max(d_lo, 0.0)
            forbidden = [(x, y) for x, y in forbidden if y > d_lo and x < d_hi]
            if not forbidden:
                continue
            edges = [-math.inf] + [v for iv in forbidden for v in iv] + [math.inf]
            pieces = [
                (max(edges[2 * m], d_lo), min(edges[2 * m + 1], d_hi))
                for m in range(len(forbidden) + 1)
            ]
            pieces = [(x, y) for x, y in pieces if x <= y]
            out.append((int(i[0]), int(j), pieces, d_lo, d_hi))
    return out


def _pair_rows(
    i: int, j: int, allowed: list[tuple[float, float]], d_lo: float, d_hi: float, z0: int
) -> tuple[list[tuple[dict[int, float], float, float]], int]:
    """Rows that keep δ = R_j − R_i in one of the ``allowed`` pieces of [d_lo, d_hi], and the
    number of binaries they use from column ``z0`` on (big-M with M = the exact reach)."""
    if len(allowed) == 1:  # the range meets a forbidden interval only at its edge
        return [({j: 1.0, i: -1.0}, allowed[0][0], allowed[0][1])], 0
    if len(allowed) == 2:  # δ ≤ b₀ (z = 0) or δ ≥ a₁ (z = 1): one binary
        b0, a1 = allowed[0][1], allowed[1][0]
        return [
            ({j: 1.0, i: -1.0, z0: -(d_hi - b0)}, -math.inf, b0),
            ({j: 1.0, i: -1.0, z0: -(a1 - d_lo)}, d_lo, math.inf),
        ], 1
    rows: list[tuple[dict[int, float], float, float]] = []
    for k, (a, b) in enumerate(allowed):
        if a > d_lo:  # δ ≥ a − (a − d_lo)(1 − z_k)
            rows.append(({j: 1.0, i: -1.0, z0 + k: -(a - d_lo)}, d_lo, math.inf))
        if b < d_hi:  # δ ≤ b + (d_hi − b)(1 − z_k)
            rows.append(({j: 1.0, i: -1.0, z0 + k: d_hi - b}, -math.inf, d_hi))
    rows.append(({z0 + k: 1.0 for k in range(len(allowed))}, 1.0, 1.0))
    return rows, len(allowed)


def _start_binaries(allowed: list[tuple[float, float]], delta: float) -> list[float]:
    """The binaries of :func:`_pair_rows` for a plan with offset ``delta``."""
    k = min(range(len(allowed)), key=lambda m: max(allowed[m][0] - delta, delta - allowed[m][1]))
    if len(allowed) == 1:
        return []
    if len(allowed) == 2:
        return [float(k)]
    return [1.0 if m == k else 0.0 for m in range(len(allowed))]


def _violated(pieces: list[_Pieces], release: np.ndarray, tol: float = 1e-6) -> list[int]:
    """Indices of the pairs whose offset lies in none of its allowed pieces."""
    out = []
    for k, (i, j, allowed, _, _) in enumerate(pieces):
        delta = release[j] - release[i]
        if not any(a - tol <= delta <= b + tol for a, b in allowed):
            out.append(k)
    return out


def solve_conflict_free_milp(
    traj: Trajectories,
    distance_m: float,
    *,
    time_limit_s: float | None = None,
    mip_gap: float = 0.0,
    buffer: Buffer | None = None,
) -> tuple[np.ndarray, dict[str, float | str]]:
    """Minimum-total-delay conflict-free releases (see the module docstring).

    Up to :data:`FULL_MODEL_PAIRS` constrained pairs, the whole model is solved at once (its
    incumbents at a time limit are better). Beyond, pairs enter lazily: first those that the
    unplanned schedule violates, then,
    round by round, every pair that the last solution violates. A round whose solution
    violates no pair is optimal for the full model (it solved a relaxation of it); a round
    whose solution does is repaired by booking first come, first served in its order. The
    bound of every round holds for the full model, so the gap reported is a true gap.
    """
    from deconflict.strategic.highs import MilpModel, solve_model

    t_start = time.perf_counter()
    first = first_come_releases(traj, distance_m, buffer=buffer)
    s, n = traj.scheduled_s, len(traj)
    total_first = float(np.sum(first - s))
    horizon = np.full(n, total_first + 1.0)
    pieces = _pair_pieces(traj, horizon, distance_m, buffer)
    if len(pieces) <= FULL_MODEL_PAIRS:
        active = set(range(len(pieces)))
    else:
        active = set(_violated(pieces, s))
    rounds, best, bound, status = 0, first, -math.inf, "first_come"
    while True:
        rounds += 1
        rows: list[tuple[dict[int, float], float, float]] = []
        start = list(first)
        for k in sorted(active):
            i, j, allowed, d_lo, d_hi = pieces[k]
            pair_rows, used = _pair_rows(i, j, allowed, d_lo, d_hi, len(start))
            rows += pair_rows
            start += _start_binaries(allowed, first[j] - first[i])
        m = len(start)
        model = MilpModel.from_rows(
            [1.0] * n + [0.0] * (m - n),
            list(s) + [0.0] * (m - n),
            list(s + horizon) + [1.0] * (m - n),
            [False] * n + [True] * (m - n),
            rows,
            offset=-float(s.sum()),
        )
        left = None if time_limit_s is None else time_limit_s - (time.perf_counter() - t_start)
        if left is not None and left <= 0:
            status = "time_limit"
            break
        result = solve_model(
            model, np.asarray(start), time_limit_s=left, mip_gap=mip_gap, presolve=True
        )
        bound = max(bound, result.bound)  # a relaxation's bound holds for the full model
        if result.x is None:
            status = result.status
            break
        candidate = np.maximum(result.x[:n], s)
        missing = _violated(pieces, candidate)
        if missing:  # repair: first come in the candidate's order, which is always feasible
            candidate = first_come_releases(
                traj, distance_m, np.argsort(candidate, kind="stable"), buffer
            )
        if np.sum(candidate - s) < np.sum(best - s):
            best = candidate
        if not missing or result.status != "optimal":
            status = result.status
            break
        active.update(missing)
    release = best
    objective = float(np.sum(release - s))
    gap = 0.0 if objective <= 0 else max(0.0, (objective - bound) / objective)
    return release, {
        "status": status,
        "solve_time_s": time.perf_counter() - t_start,
        "gap": gap if math.isfinite(bound) else math.inf,
        "pairs": float(len(active)),
        "rounds": float(rounds),
        "first_come_delay_s": total_first,
    }

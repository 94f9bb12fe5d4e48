"""A lower bound on total delay from Lagrangian relaxation of the window capacities.

Price each window k of each resource p at λ_{p,k} ≥ 0 instead of capping it at C_p.
What is left splits into one problem per origin — release its flights in order,
Δ apart, inside their proven release ranges, paying R_f − S_f plus the price of
every window the flight occupies — solved exactly by dynamic programming over the
continuous release time: the cost-to-come of flight i is R − S_i plus a step
function, so its running minimum is a step function too and the recursion carries
only its breakpoints. For any λ ≥ 0, Σ_origins min − Σ_{p,k} C_p λ_{p,k} is at most
the optimum (weak duality; every optimal plan lies in the proven ranges). The best λ
gives the LP bound of :mod:`.timeindexed` without its window restriction; λ starts
from the LP duals of the capacity rows and improves by subgradient steps.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from deconflict.strategic.problem import DCBProblem, window_index
from deconflict.strategic.ranges import WindowRanges

SAFETY_S = 1e-6
"""Subtracted per flight from the bound to cover float round-off in the recursion [s]."""


@dataclass(frozen=True)
class Prices:
    """Window prices λ_{p,k} ≥ 0 on windows first, first + 1, ... of every resource."""

    first: int
    """First priced window."""
    values: np.ndarray
    """Prices, shape (P, m) [s per flight]; windows outside cost nothing."""

    def total(self, capacity: np.ndarray) -> float:
        """Σ_{p,k} C_p λ_{p,k} [s]."""
        return float(np.sum(capacity[:, None] * self.values))

    def steps(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Windows where λ_j changes, and its value from each on: a step function of k."""
        v = np.concatenate([[0.0], self.values[j], [0.0]])
        change = np.flatnonzero(np.diff(v) != 0)
        return self.first + change, v[change + 1]


def price_of(steps: tuple[np.ndarray, np.ndarray], window: np.ndarray) -> np.ndarray:
    """λ at windows ``window`` from a step function (:meth:`Prices.steps`)."""
    ks, vals = steps
    idx = np.searchsorted(ks, window, side="right") - 1
    return np.where(idx >= 0, vals[np.maximum(idx, 0)], 0.0) if ks.size else np.zeros(window.shape)


def _origin_dp(
    problem: DCBProblem,
    seq: np.ndarray,
    steps: list[tuple[np.ndarray, np.ndarray]],
    ranges: WindowRanges,
) -> tuple[float, np.ndarray]:
    """Exact priced problem of one origin: (minimum cost [s], release per flight of seq [s])."""
    w, delta = problem.window_s, problem.separation_s
    g_start, g_value = np.array([-np.inf]), np.array([0.0])  # running min of the predecessor
    kept: list[np.ndarray] = []
    for f in seq:
        lo, hi = float(ranges.release_lo_s[f]), float(ranges.release_hi_s[f])
        res = np.flatnonzero(problem.passes[f])
        parts = [np.array([lo]), g_start[1:] + delta if np.isinf(g_start[0]) else g_start + delta]
        for j in res:
            parts.append(steps[j][0] * w - problem.eta_s[f, j])
        starts = np.unique(np.concatenate(parts))
        starts = starts[(starts >= lo) & (starts <= hi)]
        idx = np.searchsorted(g_start, starts - delta + 1e-9, side="right") - 1
        cost = starts - problem.scheduled_s[f] + g_value[np.maximum(idx, 0)]
        cost[idx < 0] = np.inf
        for j in res:
            cost += price_of(steps[j], window_index(starts + problem.eta_s[f, j], w))
        run = np.minimum.accumulate(cost)
        keep = np.concatenate([[True], run[1:] < run[:-1] - 1e-12]) & np.isfinite(run)
        g_start, g_value = starts[keep], run[keep]
        kept.append(g_start)
    release = np.empty(len(seq))
    limit = np.inf
    for i in range(len(seq) - 1, -1, -1):
        b = kept[i]
        release[i] = b[np.searchsorted(b, limit + 1e-9, side="right") - 1]
        limit = release[i] - delta
    return float(g_value[-1]), release


def lagrangian_bound(
    problem: DCBProblem, prices: Prices, ranges: WindowRanges
) -> tuple[float, np.ndarray]:
    """Lower bound on total delay for ``prices`` [s], and the priced problem's releases [s].

    ``ranges`` must hold every optimal plan (proven ranges).
    """
    steps = [prices.steps(j) for j in range(len(problem.resource_ids))]
    total = -prices.total(problem.capacity.astype(float))
    release = np.empty(len(problem))
    for seq in problem.sequences:
        cost, rel = _origin_dp(problem, seq, steps, ranges)
        if not np.isfinite(cost):
            return -np.inf, np.full(len(problem), np.nan)  # ranges hold no plan: no bound
        total += cost
        release[seq] = rel
    return total - SAFETY_S * len(problem), release


def _overflow(problem: DCBProblem, release_s: np.ndarray, prices: Prices) -> np.ndarray:
    """Subgradient: flights per priced window minus capacity, shape (P, m)."""
    windows = problem.windows(release_s)
    out = np.empty_like(prices.values)
    m = prices.values.shape[1]
    for j in range(len(problem.resource_ids)):
        k = windows[problem.passes[:, j], j] - prices.first
        k = k[(k >= 0) & (k < m)]
        out[j] = np.bincount(k, minlength=m) - float(problem.capacity[j])
    return out


def improve_bound(
    problem: DCBProblem,
    prices: Prices,
    ranges: WindowRanges,
    upper_s: float,
    iterations: int,
    deadline: float,
) -> tuple[float, Prices]:
    """Best Lagrangian bound over Polyak subgradient steps toward ``upper_s``, and its prices."""
    value, release = lagrangian_bound(problem, prices, ranges)
    best, best_prices, scale = value, prices, 1.0
    if not np.isfinite(value):
        return value, prices
    for _ in range(iterations):
        if time.perf_counter() > deadline or upper_s - best <= 1e-9 * max(1.0, upper_s):
            break
        grad = _overflow(problem, release, prices)
        norm = float(np.sum(grad * grad))
        if norm == 0:
            break
        step = scale * (upper_s - value) / norm
        prices = Prices(prices.first, np.maximum(0.0, prices.values + step * grad))
        value, release = lagrangian_bound(problem, prices, ranges)
        if value > best:
            best, best_prices = value, prices
        else:
            scale *= 0.5
    return best, best_prices

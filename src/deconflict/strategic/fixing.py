"""Lagrangian fixing: drop candidate releases that no plan better than the incumbent can use.

With window prices λ ≥ 0 (:mod:`.lagrangian`), the priced problem splits per origin
and, on the candidate releases of :mod:`.timeindexed`, is a shortest path through
each origin's flights. A forward pass (cost of the best start of the chain ending
with flight f at candidate c) and a backward pass (best finish from there) give
the least priced cost of any plan that releases f at c. Weak duality makes
``that + the other origins' minima − Σ C_p λ_{p,k}`` a lower bound on the total delay
of every such plan, so a candidate whose bound exceeds the incumbent's total is in
no optimal plan and goes. What is left is usually a small model HiGHS proves fast;
the smallest bound over all paths is itself a valid lower bound.
"""

from __future__ import annotations

import numpy as np

from deconflict.strategic.lagrangian import Prices, price_of
from deconflict.strategic.problem import DCBProblem, window_index
from deconflict.strategic.timeindexed import MERGE_S


def _own_costs(
    problem: DCBProblem, cands: tuple[np.ndarray, ...], prices: Prices
) -> list[np.ndarray]:
    """R − S_f plus the window prices of every candidate R of every flight [s]."""
    steps = [prices.steps(j) for j in range(len(problem.resource_ids))]
    out = []
    for f, c in enumerate(cands):
        cost = c - problem.scheduled_s[f]
        for j in np.flatnonzero(problem.passes[f]):
            cost = cost + price_of(
                steps[j], window_index(c + problem.eta_s[f, j], problem.window_s)
            )
        out.append(cost)
    return out


def _through(
    seq: np.ndarray, cands: tuple[np.ndarray, ...], own: list[np.ndarray], delta: float
) -> tuple[list[np.ndarray], float]:
    """Least priced cost of the origin's chain through each candidate, and the chain minimum."""
    fwd = [own[int(seq[0])]]
    for f, g in zip(seq[:-1], seq[1:], strict=True):
        best = np.minimum.accumulate(fwd[-1])
        idx = np.searchsorted(cands[f], cands[g] - delta + MERGE_S, side="right") - 1
        fwd.append(own[int(g)] + np.where(idx >= 0, best[np.maximum(idx, 0)], np.inf))
    bwd = [own[int(seq[-1])]]
    for f, g in zip(seq[-2::-1], seq[:0:-1], strict=True):
        best = np.minimum.accumulate(bwd[-1][::-1])[::-1]
        idx = np.searchsorted(cands[g], cands[f] + delta - MERGE_S, side="left")
        ok = idx < cands[g].size
        bwd.append(own[int(f)] + np.where(ok, best[np.minimum(idx, cands[g].size - 1)], np.inf))
    bwd.reverse()
    through = [fw + bw - own[int(f)] for f, fw, bw in zip(seq, fwd, bwd, strict=True)]
    return through, float(fwd[-1].min())


def fix_candidates(
    problem: DCBProblem,
    cands: tuple[np.ndarray, ...],
    prices: Prices,
    upper_s: float,
    tolerance_s: float,
) -> tuple[tuple[np.ndarray, ...], float]:
    """Candidates that a plan of total delay ≤ ``upper_s`` may still use, and a lower bound.

    Args:
        problem: the DCB instance.
        cands: candidate releases per flight that hold an optimal plan [s].
        prices: window prices λ ≥ 0.
        upper_s: total delay of the incumbent [s].
        tolerance_s: slack kept on the comparison for float noise [s].

    Returns:
        The surviving candidates per flight (each keeps at least one) and the priced
        problem's minimum over ``cands`` (a lower bound on the optimum) [s].
    """
    own = _own_costs(problem, cands, prices)
    parts = [_through(seq, cands, own, problem.separation_s) for seq in problem.sequences]
    bound = sum(m for _, m in parts) - prices.total(problem.capacity.astype(float))
    out = list(cands)
    for seq, (through, minimum) in zip(problem.sequences, parts, strict=True):
        for f, t in zip(seq, through, strict=True):
            keep = t - minimum + bound <= upper_s + tolerance_s
            out[int(f)] = cands[int(f)][keep] if keep.any() else cands[int(f)][[int(np.argmin(t))]]
    return tuple(out), bound

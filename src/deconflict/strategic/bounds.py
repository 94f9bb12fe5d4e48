"""Bounds for the DCB MILP: a lower bound on total delay, and window ranges that hold an optimum.

Lower bound (any resource p): relax the problem to p alone, keep only each flight's
separation-only release, and the single-resource problem — at most C_p arrivals per
window, arrival ≥ ready time, minimise total arrival — is solved exactly by giving
flights, in order of ready time, the earliest window with room (an exchange
argument: max(r, t) has decreasing differences in r, so the earlier-ready flight
never loses by taking the earlier window).

Upper bounds on each release in every optimal plan, from two arguments (only the second with a
minimum spacing):

* *blocking*: in an optimum no flight can be moved earlier, so every instant between
  a flight's earliest possible release (given its predecessor) and its release is
  blocked by a full window at some resource. Along one origin these intervals are
  disjoint; a full window at p blocks at most W + (spread of T_{·,p}) seconds of
  them. Hence R_f ≤ ES_f + Σ_p F_p (W + spread_p), with F_p the windows at p that can
  be full (at least C_p flights may arrive there), refined to a fixed point.
* *budget*: a plan no worse than the heuristic's has total delay ≤ UB; delaying f to
  r forces r + jΔ on its j-th successor, so Σ_j max(0, r + jΔ − ES_{f+j}) ≤
  UB − Σ_g (ES_g − S_g).
"""

from __future__ import annotations

import numpy as np

from deconflict.strategic.problem import DCBProblem, window_index


def single_resource_lower_bound(problem: DCBProblem) -> float:
    """Largest over resources of the exact single-resource relaxation's total delay [s].

    With a minimum spacing s the single-resource problem also keeps passages s apart; the
    greedy (each flight, in order of ready time, at the earliest time ≥ its ready time and
    s after the one before that has room in its window) is still exact: by induction its
    i-th passage is no later than the i-th of any feasible plan, since every earlier greedy
    passage in that plan's window would be in that window in the plan too.
    """
    base = float(np.sum(problem.earliest_s - problem.scheduled_s))
    best = base
    w, s = problem.window_s, problem.min_spacing_s
    for j in range(len(problem.resource_ids)):
        on = problem.passes[:, j]
        ready = np.sort(problem.earliest_s[on] + problem.eta_s[on, j])
        cap = int(problem.capacity[j])
        extra, k, used, last = 0.0, np.iinfo(np.int64).min, 0, -np.inf
        for r in ready:
            t = max(float(r), last + s)
            kt = int(window_index(t, w))
            if kt == k and used == cap:
                kt, t = k + 1, (k + 1) * w
            if kt != k:
                k, used = kt, 0
            used += 1
            last = t
            extra += t - r
        best = max(best, base + extra)
    return best


def _budget_bound(problem: DCBProblem, upper_total_s: float) -> np.ndarray:
    """Per-flight release bound from the delay budget (see module docstring) [s]."""
    es, delta = problem.earliest_s, problem.separation_s
    slack = max(0.0, upper_total_s - float(np.sum(es - problem.scheduled_s)))
    out = np.empty(len(problem))
    for seq in problem.sequences:
        m = len(seq)
        e = es[seq]
        # shift[i, j] = (j - i) Δ - ES_j for j >= i: excess of flight i's successor j at r is
        # max(0, r + shift[i, j]).
        steps = np.arange(m)
        shift = (steps[None, :] - steps[:, None]) * delta - e[None, :]
        shift = np.where(steps[None, :] >= steps[:, None], shift, -np.inf)
        lo, hi = e.copy(), e + slack
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            excess = np.maximum(0.0, mid[:, None] + shift).sum(axis=1)
            ok = excess <= slack
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        out[seq] = hi
    return out


def _blocking_bound(problem: DCBProblem, cap_s: np.ndarray, rounds: int = 4) -> np.ndarray:
    """Per-flight release bound from the blocking argument, refined ``rounds`` times [s]."""
    w, es, passes = problem.window_s, problem.earliest_s, problem.passes
    upper = cap_s.copy()
    for _ in range(rounds):
        lo = problem.windows(es)
        hi = problem.windows(upper)
        new = es.copy()
        for j in range(len(problem.resource_ids)):
            on = passes[:, j]
            if not on.any():
                continue
            base = int(lo[on, j].min())
            cand = np.zeros(int(hi[on, j].max()) - base + 2, dtype=np.int64)
            np.add.at(cand, lo[on, j] - base, 1)
            np.add.at(cand, hi[on, j] - base + 1, -1)
            can_fill = np.cumsum(cand) >= problem.capacity[j]
            for seq in problem.sequences:
                s = seq[on[seq]]
                if s.size == 0:
                    continue
                eta = problem.eta_s[s, j]
                k0, k1 = int(lo[s, j].min()) - base, int(hi[s, j].max()) - base
                full = int(np.sum(can_fill[k0 : k1 + 1]))
                new[seq] += full * (w + float(eta.max() - eta.min()))
        upper = np.minimum(upper, new)
    return upper


def release_upper_bounds(problem: DCBProblem, heuristic_release_s: np.ndarray) -> np.ndarray:
    """Release bound per flight that every optimal plan keeps, widened to hold the heuristic's.

    Args:
        problem: the DCB instance.
        heuristic_release_s: a feasible plan (its total delay is the budget), shape (n,) [s].

    Returns:
        Upper bound per flight, shape (n,) [s].
    """
    budget = _budget_bound(problem, problem.total_delay_s(heuristic_release_s))
    # A flight held by spacing waits behind a passage, not a full window: the blocking
    # argument does not hold then, the budget does.
    blocking = _blocking_bound(problem, budget) if problem.min_spacing_s == 0 else budget
    return np.maximum(np.minimum(budget, blocking), heuristic_release_s)

"""Window ranges: which windows each flight may use in the MILP, proven or narrowed."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from deconflict.strategic.bounds import release_upper_bounds
from deconflict.strategic.problem import DCBProblem

EPSILON_S = 1e-3
"""Margin that keeps the latest release of a range strictly inside its last window [s]."""


@dataclass(frozen=True)
class WindowRanges:
    """Windows each flight may use at each resource, and the release interval they allow."""

    lo: np.ndarray
    """First window, shape (n, P) [int]; -1 where the flight does not pass."""
    hi: np.ndarray
    """Last window, shape (n, P) [int]; -1 where the flight does not pass."""
    release_lo_s: np.ndarray
    """Earliest release inside the ranges, shape (n,) [s]."""
    release_hi_s: np.ndarray
    """Latest release inside the ranges, shape (n,) [s]."""
    proven: bool
    """Every optimal plan lies inside (else: narrowed around a plan)."""

    @property
    def width(self) -> int:
        """Window boundaries inside all ranges together (a size measure)."""
        return int(np.sum(self.hi - self.lo))


def consistent_ranges(
    problem: DCBProblem,
    release_lo_s: np.ndarray,
    release_hi_s: np.ndarray,
    proven: bool,
    keep_s: np.ndarray | None = None,
) -> WindowRanges:
    """Ranges from a release interval per flight, tightened along each origin's chain.

    R_next ≥ R + Δ lifts each successor's earliest release and lowers each predecessor's
    latest; the windows are those of the interval ends. The plan ``keep_s`` (shape (n,) [s]),
    if given, stays inside: the chain's sums and differences of Δ round differently from the
    plan's own, and may otherwise cut it by an ulp, off the window start it sits on.
    """
    r_lo = np.array(release_lo_s, dtype=float)
    r_hi = np.array(release_hi_s, dtype=float)
    delta = problem.separation_s
    for seq in problem.sequences:
        for a, c in zip(seq[:-1], seq[1:], strict=True):
            r_lo[c] = max(r_lo[c], r_lo[a] + delta)
        for a, c in zip(seq[-2::-1], seq[:0:-1], strict=True):
            r_hi[a] = min(r_hi[a], r_hi[c] - delta)
    if np.any(r_lo > r_hi + 1e-6):
        raise AssertionError("empty release interval: the ranges exclude every plan")
    if keep_s is not None:
        r_lo, r_hi = np.minimum(r_lo, keep_s), np.maximum(r_hi, keep_s)
    r_hi = np.maximum(r_hi, r_lo)  # float noise of a plan held exactly Δ behind another
    return WindowRanges(problem.windows(r_lo), problem.windows(r_hi), r_lo, r_hi, proven)


def proven_ranges(problem: DCBProblem, incumbent_s: np.ndarray) -> WindowRanges:
    """Ranges that hold every optimal plan (and ``incumbent_s``), from :mod:`.bounds`."""
    upper = release_upper_bounds(problem, incumbent_s)
    return consistent_ranges(problem, problem.earliest_s, upper, proven=True, keep_s=incumbent_s)


def narrowed_ranges(
    problem: DCBProblem,
    around: WindowRanges,
    center_s: np.ndarray,
    margin_windows: int,
    free: np.ndarray | None = None,
) -> WindowRanges:
    """``around`` cut to ``margin_windows`` windows either side of the plan ``center_s``.

    Flights outside the mask ``free`` (shape (n,) [bool]) are fixed at ``center_s``.
    """
    w, eta = problem.window_s, np.nan_to_num(problem.eta_s)
    passes = problem.passes
    mid = problem.windows(center_s)
    lo_win = np.maximum(around.lo, mid - margin_windows)
    hi_win = np.minimum(around.hi, mid + margin_windows)
    r_lo = np.where(passes, lo_win * w - eta, -math.inf).max(axis=1)
    r_hi = np.where(passes, (hi_win + 1) * w - EPSILON_S - eta, math.inf).min(axis=1)
    r_lo = np.minimum(np.maximum(r_lo, around.release_lo_s), center_s)
    r_hi = np.maximum(np.minimum(r_hi, around.release_hi_s), center_s)
    if free is not None:
        r_lo, r_hi = np.where(free, r_lo, center_s), np.where(free, r_hi, center_s)
    return consistent_ranges(problem, r_lo, r_hi, proven=False, keep_s=center_s)


def narrowed_by_time(
    problem: DCBProblem,
    around: WindowRanges,
    center_s: np.ndarray,
    half_width_s: float,
    free: np.ndarray | None = None,
) -> WindowRanges:
    """``around`` cut to ``half_width_s`` either side of the plan ``center_s`` (the local
    models of a spacing problem, whose flights wait seconds behind passages, not windows);
    flights outside the mask ``free`` are fixed at ``center_s``."""
    r_lo = np.minimum(np.maximum(around.release_lo_s, center_s - half_width_s), center_s)
    r_hi = np.maximum(np.minimum(around.release_hi_s, center_s + half_width_s), center_s)
    if free is not None:
        r_lo, r_hi = np.where(free, r_lo, center_s), np.where(free, r_hi, center_s)
    return consistent_ranges(problem, r_lo, r_hi, proven=False, keep_s=center_s)

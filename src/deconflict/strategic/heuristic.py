"""Heuristic DCB (the paper's Algorithm 1, multi-resource): online admission of departures.

A :class:`DCBBook` holds the booked releases per origin and the flights booked in
every window of every constrained resource. :meth:`DCBBook.admit` answers a
departure request at once with the earliest release that keeps departure
separation and leaves room in every window the flight will occupy, and books it.
The whole-schedule planner admits flights in order of scheduled departure; the
simulator hook (:mod:`.online`) admits flights as their requests arrive.
"""

from __future__ import annotations

import bisect
import math
import time

import numpy as np

from deconflict.strategic.bounds import single_resource_lower_bound
from deconflict.strategic.problem import WINDOW_TOLERANCE, DCBProblem

_SEP_TOLERANCE_S = 1e-9


class DCBBook:
    """Window occupancy and booked releases: the state of online heuristic DCB."""

    def __init__(self, problem: DCBProblem) -> None:
        self.problem = problem
        self._counts: list[dict[int, int]] = [{} for _ in problem.resource_ids]
        self._booked: dict[int, list[float]] = {}  # origin -> sorted booked releases [s]
        self._resources = [np.flatnonzero(row) for row in problem.passes]
        self._passages: list[list[float]] = [[] for _ in problem.resource_ids]
        """Per resource, the booked passage times, sorted [s] (for the minimum spacing)."""
        self.release_s = np.full(len(problem), np.nan)
        """Booked release per flight, shape (n,) [s]; NaN = not booked yet."""

    def _window(self, arrival_s: float) -> int:
        return math.floor(arrival_s / self.problem.window_s + WINDOW_TOLERANCE)

    def earliest(self, flight: int, now_s: float = -math.inf, *, fifo: bool = True) -> float:
        """Earliest admissible release of ``flight`` at or after ``now_s`` [s], without booking.

        Args:
            flight: flight index in the problem.
            now_s: time of the request; the release is never earlier [s].
            fifo: also keep the flight behind every flight already booked at its origin
                (the vertiport queue of Algorithm 1); else fit it into any gap of at least
                Δ on both sides.
        """
        p = self.problem
        delta, w = p.separation_s, p.window_s
        booked = self._booked.get(int(p.origin[flight]), [])
        t = max(now_s, float(p.scheduled_s[flight]))
        if fifo and booked:
            t = max(t, booked[-1] + delta)
        while True:
            start = t
            i = bisect.bisect_right(booked, t - delta + _SEP_TOLERANCE_S)
            while i < len(booked) and booked[i] < t + delta - _SEP_TOLERANCE_S:
                t = booked[i] + delta
                i += 1
            for j in self._resources[flight]:
                eta = float(p.eta_s[flight, j])
                k = self._window(t + eta)
                if self._counts[j].get(k, 0) >= p.capacity[j]:
                    t = max((k + 1) * w - eta, math.nextafter(t, math.inf))
                if p.min_spacing_s > 0:
                    t = self._spaced(int(j), t, eta)
            if t == start:
                return t

    def _spaced(self, resource: int, t: float, eta: float) -> float:
        """The earliest release >= ``t`` whose passage at ``resource`` is at least the minimum
        spacing from every booked passage there."""
        s = self.problem.min_spacing_s
        passages = self._passages[resource]
        i = bisect.bisect_right(passages, t + eta - s + _SEP_TOLERANCE_S)
        while i < len(passages) and passages[i] < t + eta + s - _SEP_TOLERANCE_S:
            t = passages[i] + s - eta
            i += 1
        return t

    def book(self, flight: int, release_s: float) -> None:
        """Record ``flight`` as released at ``release_s`` [s] (unchecked: see ``verify_plan``)."""
        p = self.problem
        if not np.isnan(self.release_s[flight]):
            raise ValueError(f"flight {p.flight_id[flight]} is booked already")
        self.release_s[flight] = release_s
        bisect.insort(self._booked.setdefault(int(p.origin[flight]), []), release_s)
        for j in self._resources[flight]:
            k = self._window(release_s + float(p.eta_s[flight, j]))
            self._counts[j][k] = self._counts[j].get(k, 0) + 1
            bisect.insort(self._passages[j], release_s + float(p.eta_s[flight, j]))

    def admit(self, flight: int, now_s: float = -math.inf, *, fifo: bool = True) -> float:
        """Answer a departure request: the earliest admissible release [s], booked."""
        t = self.earliest(flight, now_s, fifo=fifo)
        self.book(flight, t)
        return t


def heuristic_releases(problem: DCBProblem) -> np.ndarray:
    """Admit every flight in order of scheduled departure (ties by index), FIFO per origin.

    Returns:
        Release per flight, shape (n,) [s].
    """
    book = DCBBook(problem)
    for f in np.argsort(problem.scheduled_s, kind="stable"):
        book.admit(int(f))
    return book.release_s


def solve_heuristic(problem: DCBProblem) -> tuple[np.ndarray, dict[str, float | str]]:
    """Heuristic releases and diagnostics: ``solve_time_s``, ``status``, ``lower_bound_s``
    (single-resource bound on the optimum [s]) and ``gap`` (relative excess over it, at least
    the true optimality gap)."""
    t0 = time.perf_counter()
    release = heuristic_releases(problem)
    elapsed = time.perf_counter() - t0
    total = problem.total_delay_s(release)
    lower = min(single_resource_lower_bound(problem), total)
    gap = (total - lower) / total if total - lower > 1e-9 * max(1.0, total) + 1e-6 else 0.0
    return release, {
        "solve_time_s": elapsed,
        "status": "heuristic",
        "lower_bound_s": lower,
        "gap": gap,
    }

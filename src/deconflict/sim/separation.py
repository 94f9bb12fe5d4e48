"""Exact pairwise separation inside every step, and the separation-event log.

Within one step each aircraft moves along its route at its step-average speed,
so its path is piecewise linear in time, with at most one kink (a waypoint
passed) and possibly a late start (departure) or early end (arrival). For every
pair the step splits into at most three intervals on which both move linearly;
the closest approach on each is found in closed form
(:func:`deconflict.sim.kernel.closest_approach`). A pair therefore cannot slip
through a threshold between samples.

A broad phase skips pairs that cannot come within the largest threshold: no
point of a path in the step is farther from its end point than the distance
flown in the step.

:class:`SeparationMonitor` finds the near pairs with a uniform grid over the airborne
aircraft and keeps state only for open encounters (:mod:`deconflict.sim.broadphase` says
why), so its memory and time follow the traffic in the air. :class:`DenseSeparationMonitor`
is the earlier kernel, with state for every pair of slots (O(batch × n²) memory, a check
before allocating); it stays as the reference the sparse one is tested and benchmarked
against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deconflict.errors import InputError
from deconflict.sim.broadphase import near_candidates, sparse_separation_kernel
from deconflict.sim.kernel import separation_kernel
from deconflict.sim.memory import PAIR_MEMORY_LIMIT_GIB, pair_memory_limit_bytes

LEVELS = ("lowc", "nmac", "mac")
"""Separation levels, from the largest threshold to the smallest."""

EVENT_COLUMNS = (
    "episode",
    "flight_a",
    "flight_b",
    "level",
    "first_step",
    "last_step",
    "min_distance_m",
    "t_min_s",
)
"""Columns of the separation-event log."""

_BROAD_PHASE_SLACK_M = 1.0
"""Keeps float rounding from dropping a pair exactly at the broad-phase edge [m]."""


@dataclass
class StepPaths:
    """Piecewise-linear path of every flight within one step, shape (batch, n_max) unless noted.

    Times are relative to the step start, in [0, dt]. Entries of inactive
    flights are stale and must be ignored.
    """

    active: np.ndarray
    """Flight is airborne at some time in the step [bool]."""
    t_start: np.ndarray
    """Time the flight is first airborne in the step (departure time or 0) [s]."""
    t_kink: np.ndarray
    """Time it passes a waypoint (``t_end`` if none) [s]."""
    t_end: np.ndarray
    """Time it is last airborne in the step (arrival time or dt) [s]."""
    p_start: np.ndarray
    """Position at ``t_start``, (batch, n_max, 2) [m]."""
    p_kink: np.ndarray
    """Position at ``t_kink``, (batch, n_max, 2) [m]."""
    p_end: np.ndarray
    """Position at ``t_end``, (batch, n_max, 2) [m]."""
    flown_m: np.ndarray
    """Distance flown in the step [m]."""
    stays: np.ndarray
    """Flight is still airborne at the end of the step (has not arrived) [bool]."""

    @classmethod
    def empty(cls, batch: int, n_max: int) -> StepPaths:
        """Buffers for a batch, reused from step to step."""
        shape = (batch, n_max)
        return cls(
            active=np.zeros(shape, dtype=bool),
            t_start=np.zeros(shape),
            t_kink=np.zeros(shape),
            t_end=np.zeros(shape),
            p_start=np.zeros((*shape, 2)),
            p_kink=np.zeros((*shape, 2)),
            p_end=np.zeros((*shape, 2)),
            flown_m=np.zeros(shape),
            stays=np.zeros(shape, dtype=bool),
        )


_BYTES_PER_PAIR = 16
"""Pair index arrays: two int64 per pair [bytes]."""
_BYTES_PER_PAIR_LEVEL = 1 + 8 + 8 + 8
"""Pair state per episode and level: inside flag, first step, minimum distance, its time."""


def pair_memory_bytes(batch: int, n_max: int, levels: int) -> int:
    """Bytes of the O(batch × n_max²) pair state of :class:`DenseSeparationMonitor`."""
    pairs = n_max * (n_max - 1) // 2
    return pairs * (_BYTES_PER_PAIR + batch * levels * _BYTES_PER_PAIR_LEVEL)


def check_pair_memory(batch: int, n_max: int, levels: int) -> None:
    """Refuse, before allocating, a batch whose pair state would not fit the memory limit.

    Raises:
        InputError: with the estimate, the limit and the way around it.
    """
    need, limit = pair_memory_bytes(batch, n_max, levels), pair_memory_limit_bytes()
    if need > limit:
        raise InputError(
            f"{batch} episode(s) of up to {n_max:,} flights need about {need / 2**30:,.1f} GiB "
            f"of pair state (it grows with flights²), above the limit of "
            f"{limit / 2**30:.1f} GiB (min of {PAIR_MEMORY_LIMIT_GIB:g} GiB and half the "
            "physical memory; DECONFLICT_PAIR_MEMORY_GIB sets another): fly fewer flights per "
            "episode (--flights-per-route, or split the demand file) or fewer episodes "
            "together (--batch-size)"
        )


class DenseSeparationMonitor:
    """Finds every threshold encounter of every pair, exactly, and logs them (dense pair state).

    It also counts, at sampled instants, the pairs inside each threshold (the
    paper basis, SPEC §3.1): at every whole second and at every decision
    instant (the end of each ``steps_per_decision``-th step).

    An *encounter* at a level starts when a pair that was outside the threshold
    at the end of the previous step comes inside it during a step, and ends
    with the last step during which the pair is inside (or when one of the two
    arrives). One log row per (pair, level, encounter) holds its first and last
    step, its minimum distance and the time of that minimum.
    """

    def __init__(
        self,
        batch: int,
        n_max: int,
        thresholds_m: tuple[float, ...],
        dt_s: float = 1.0,
        steps_per_decision: int = 5,
    ) -> None:
        self.thresholds_m = np.asarray(thresholds_m, dtype=float)  # (levels,) [m], decreasing
        self.dt_s = dt_s
        self.steps_per_decision = steps_per_decision
        levels = len(self.thresholds_m)
        self._instant = np.zeros((batch, levels), dtype=np.int64)
        self.samples_1s = np.zeros((batch, levels), dtype=np.int64)
        """Pairs inside each threshold, summed over the whole-second instants, (batch, levels)."""
        self.samples_decision = np.zeros((batch, levels), dtype=np.int64)
        """Pairs inside each threshold, summed over the decision instants, (batch, levels)."""
        check_pair_memory(batch, n_max, levels)
        self.pair_i, self.pair_j = np.triu_indices(n_max, k=1)  # (P,)
        shape = (batch, len(self.pair_i), len(self.thresholds_m))
        self._inside = np.zeros(shape, dtype=bool)  # inside at the end of the previous step
        self._first_step = np.zeros(shape, dtype=np.int64)
        self._min_d = np.full(shape, np.inf)  # [m]
        self._t_min = np.zeros(shape)  # [s]
        self._rows: list[dict[str, np.ndarray]] = []
        self._taken = 0  # rows handed out by take_ended
        self.pairs_examined = 0
        """Pairs that passed the broad phase, over the whole run (diagnostics)."""

    def take_ended(self, level: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(episode, flight_a, flight_b) of the encounters at ``level`` (an index of
        ``thresholds_m``) that ended since the last call (since the start, at the first)."""
        rows, self._taken = self._rows[self._taken :], len(self._rows)
        if not rows:
            return _NO_PAIRS
        at = np.concatenate([r["level"] for r in rows]) == level
        b, i, j = (
            np.concatenate([r[k] for r in rows])[at] for k in ("episode", "flight_a", "flight_b")
        )
        return b, i, j

    def update(
        self, step: int, t0_s: float, paths: StepPaths, flight: np.ndarray | None = None
    ) -> None:
        """Process the step with index ``step`` that starts at time ``t0_s`` [s].

        Slots are flights here: ``flight`` must be None or ``arange(n_max)`` in every row.
        """
        ended, examined = separation_kernel(
            step,
            t0_s,
            self.thresholds_m,
            _BROAD_PHASE_SLACK_M,
            paths.active,
            paths.t_start,
            paths.t_kink,
            paths.t_end,
            paths.p_start,
            paths.p_kink,
            paths.p_end,
            paths.flown_m,
            paths.stays,
            self._inside,
            self._first_step,
            self._min_d,
            self._t_min,
            self._instant,
        )
        self.pairs_examined += examined
        t_end = t0_s + self.dt_s
        if abs(t_end - round(t_end)) < 1e-9:
            self.samples_1s += self._instant
        if (step + 1) % self.steps_per_decision == 0:
            self.samples_decision += self._instant
        if len(ended):
            self._emit(ended[:, 0], ended[:, 1], ended[:, 2], step)

    def _emit(self, b: np.ndarray, p: np.ndarray, level: np.ndarray, last_step: int) -> None:
        self._rows.append(
            {
                "episode": b,
                "flight_a": self.pair_i[p],
                "flight_b": self.pair_j[p],
                "level": level,
                "first_step": self._first_step[b, p, level],
                "last_step": np.full(b.size, last_step, dtype=np.int64),
                "min_distance_m": self._min_d[b, p, level],
                "t_min_s": self._t_min[b, p, level],
            }
        )

    def close(self, last_step: int) -> dict[str, np.ndarray]:
        """Flush encounters still open after ``last_step``; return the event log columns."""
        b, p, level = np.nonzero(self._inside)
        if b.size:
            self._emit(b, p, level, last_step)
            self._inside[:] = False
        if not self._rows:
            return {
                k: np.zeros(0, dtype=float if k.endswith(("_s", "_m")) else np.int64)
                for k in EVENT_COLUMNS
            }
        return {k: np.concatenate([r[k] for r in self._rows]) for k in EVENT_COLUMNS}


_NO_PAIRS = (np.zeros(0, dtype=np.int64),) * 3
"""No encounter: the empty (episode, flight_a, flight_b) of ``take_ended``."""

_EMPTY_EVENTS = {
    k: np.zeros(0, dtype=float if k.endswith(("_s", "_m")) else np.int64) for k in EVENT_COLUMNS
}


class EventLog:
    """Separation events as growing column buffers: rows are appended in place (capacity
    doubles), and :meth:`columns` returns views, so the log is never held twice."""

    def __init__(self) -> None:
        self._n = 0
        self._cols = {k: v.copy() for k, v in _EMPTY_EVENTS.items()}

    def __len__(self) -> int:
        return self._n

    def append(self, rows: dict[str, np.ndarray]) -> None:
        """Append rows given as one array per column of :data:`EVENT_COLUMNS`."""
        k = len(rows["episode"])
        if not k:
            return
        need = self._n + k
        for name, col in self._cols.items():
            if need > len(col):
                grown = np.empty(max(need, 2 * len(col), 1024), dtype=col.dtype)
                grown[: self._n] = col[: self._n]
                self._cols[name] = col = grown
            col[self._n : need] = rows[name]
        self._n = need

    def columns(self) -> dict[str, np.ndarray]:
        """The log so far, one view per column of :data:`EVENT_COLUMNS`."""
        return {k: v[: self._n] for k, v in self._cols.items()}


class SeparationMonitor:
    """Exact separation with a grid broad phase and pair state only for open encounters.

    The same encounters, counts and event order as :class:`DenseSeparationMonitor` (see
    there for the definitions), with events in flight indices, not slots: slot ``n`` of
    episode ``b`` holds flight ``flight[b, n]`` of that episode, so slots can be reused.

    Args:
        batch: episodes.
        n_flights: the most flights in one episode (flight indices are below it).
        thresholds_m: (LoWC, NMAC, MAC) [m], decreasing.
        dt_s: step [s].
        steps_per_decision: steps per decision interval.
    """

    def __init__(
        self,
        batch: int,
        n_flights: int,
        thresholds_m: tuple[float, ...],
        dt_s: float = 1.0,
        steps_per_decision: int = 5,
    ) -> None:
        self.thresholds_m = np.asarray(thresholds_m, dtype=float)  # (levels,) [m], decreasing
        self.dt_s = dt_s
        self.steps_per_decision = steps_per_decision
        if batch * float(n_flights) ** 2 >= 2.0**62:
            raise InputError(
                f"{batch} episode(s) of {n_flights:,} flights are too many to number their "
                "pairs in 64 bits: fly fewer episodes together (--batch-size)"
            )
        self.n_flights = max(int(n_flights), 1)
        levels = len(self.thresholds_m)
        self._instant = np.zeros((batch, levels), dtype=np.int64)
        self.samples_1s = np.zeros((batch, levels), dtype=np.int64)
        """Pairs inside each threshold, summed over the whole-second instants, (batch, levels)."""
        self.samples_decision = np.zeros((batch, levels), dtype=np.int64)
        """Pairs inside each threshold, summed over the decision instants, (batch, levels)."""
        self._key = np.zeros(0, dtype=np.int64)  # (K,) open encounters, sorted
        self._inside = np.zeros((0, levels), dtype=bool)  # (K, levels)
        self._first = np.zeros((0, levels), dtype=np.int64)
        self._min_d = np.zeros((0, levels))  # [m]
        self._t_min = np.zeros((0, levels))  # [s]
        self.log = EventLog()
        self._taken = 0  # log rows handed out by take_ended
        self.pairs_examined = 0
        """Pairs that passed the broad phase, over the whole run (diagnostics)."""

    def take_ended(self, level: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(episode, flight_a, flight_b) of the encounters at ``level`` (an index of
        ``thresholds_m``) that ended since the last call (since the start, at the first)."""
        cols = self.log.columns()
        start, self._taken = self._taken, len(self.log)
        at = cols["level"][start:] == level
        b, i, j = (cols[k][start:][at] for k in ("episode", "flight_a", "flight_b"))
        return b, i, j

    def candidates(self, paths: StepPaths) -> np.ndarray:
        """Slot pairs (episode, i, j) of the step that the grid finds near, shape (k, 3)."""
        broad = float(self.thresholds_m[0]) + _BROAD_PHASE_SLACK_M
        return near_candidates(paths.active, paths.p_end, paths.flown_m, broad)

    @property
    def open_encounters(self) -> int:
        """Pairs inside some threshold at the end of the last step (the pair state's rows)."""
        return len(self._key)

    def update(
        self,
        step: int,
        t0_s: float,
        paths: StepPaths,
        flight: np.ndarray,
        candidates: np.ndarray | None = None,
    ) -> None:
        """Process step ``step`` starting at ``t0_s`` [s]; ``flight`` (batch, n_slots) maps
        slots to flight indices; ``candidates``: the step's :meth:`candidates`, if known."""
        if candidates is None:
            candidates = self.candidates(paths)
        out = sparse_separation_kernel(
            step,
            t0_s,
            self.thresholds_m,
            candidates,
            flight,
            self.n_flights,
            paths.t_start,
            paths.t_kink,
            paths.t_end,
            paths.p_start,
            paths.p_kink,
            paths.p_end,
            paths.flown_m,
            paths.stays,
            self._key,
            self._inside,
            self._first,
            self._min_d,
            self._t_min,
            self._instant,
        )
        self._key, self._inside, self._first, self._min_d, self._t_min = out[:5]
        ended_int, ended_flt, examined = out[5], out[6], out[7]
        self.pairs_examined += examined
        t_end = t0_s + self.dt_s
        if abs(t_end - round(t_end)) < 1e-9:
            self.samples_1s += self._instant
        if (step + 1) % self.steps_per_decision == 0:
            self.samples_decision += self._instant
        if len(ended_int):
            self._emit(ended_int, ended_flt, step)

    def _emit(self, ints: np.ndarray, flts: np.ndarray, last_step: int) -> None:
        self.log.append(
            {
                "episode": ints[:, 0],
                "flight_a": ints[:, 1],
                "flight_b": ints[:, 2],
                "level": ints[:, 3],
                "first_step": ints[:, 4],
                "last_step": np.full(len(ints), last_step, dtype=np.int64),
                "min_distance_m": flts[:, 0],
                "t_min_s": flts[:, 1],
            }
        )

    def close(self, last_step: int) -> dict[str, np.ndarray]:
        """Flush encounters still open after ``last_step``; return the event log columns."""
        k, level = np.nonzero(self._inside)
        if k.size:
            key = self._key[k]
            f2 = self.n_flights * self.n_flights
            b, rest = key // f2, key % f2
            ints = np.stack(
                [b, rest // self.n_flights, rest % self.n_flights, level, self._first[k, level]],
                axis=1,
            )
            flts = np.stack([self._min_d[k, level], self._t_min[k, level]], axis=1)
            self._emit(ints, flts, last_step)
            self._inside[:] = False
        return self.log.columns()

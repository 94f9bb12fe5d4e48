"""Flight slots reused after arrival: the simulated state holds the aircraft in the air, and
a per-flight ledger holds every flight's outcome.

A flight takes a free slot at the start of the step in which it departs (its release falls
before the step's end, the same test the kinematics kernel departs it by) and gives the slot
back at the end of the step in which it arrives or collides, after its outcome (times,
alerts, final position) is copied to its row of the ledger. A flight arriving and another
departing in the same step are both in the air during that step, so they hold two slots;
the next step's departures reuse the freed one. Slots number as many as the most flights
airborne in one step (capacity doubles when needed), so the kernels' cost and the slot
arrays follow peak airborne traffic, not flights of the day.

Admission is just in time, so it needs release times that no decision hook changes; the
simulator uses slots only without hooks (:meth:`deconflict.sim.simulator.Simulator.run`).
"""

from __future__ import annotations

import numba
import numpy as np

from deconflict.sim.kernel import ARRIVED, WAITING
from deconflict.sim.state import TrafficState

_jit = numba.njit(cache=True, nogil=True)

_COPIED = (
    "status",
    "s_m",
    "speed_mps",
    "target_mps",
    "xy_m",
    "depart_s",
    "arrive_s",
    "alerts",
    "commands",
    "collide_s",
    "mark_s",
)
"""Slot fields copied to the ledger when a flight leaves its slot."""
_FLOATS = ("s_m", "speed_mps", "target_mps", "depart_s", "arrive_s", "collide_s", "mark_s")
"""The float fields of :data:`_COPIED`."""
_INTS = ("alerts", "commands")
"""The integer fields of :data:`_COPIED`."""


@_jit
def _admit(
    t: float,
    dt: float,
    queue: np.ndarray,
    n_queue: np.ndarray,
    next_q: np.ndarray,
    f_release: np.ndarray,
    slot_flight: np.ndarray,
) -> int:
    """Give a free slot to every queued flight released before ``t + dt``; returns 0, or
    (changing nothing) the slot capacity the admissions need when it is too small."""
    batch, cap = slot_flight.shape
    need = 0
    for b in range(batch):
        q = next_q[b]
        while q < n_queue[b] and f_release[b, queue[b, q]] < t + dt:
            q += 1
        busy = 0
        for n in range(cap):
            busy += slot_flight[b, n] >= 0
        need = max(need, busy + q - next_q[b])
    if need > cap:
        return need
    for b in range(batch):
        n = 0
        while next_q[b] < n_queue[b] and f_release[b, queue[b, next_q[b]]] < t + dt:
            while slot_flight[b, n] >= 0:
                n += 1
            slot_flight[b, n] = queue[b, next_q[b]]
            next_q[b] += 1
    return 0


@_jit
def _seat(
    slot_flight: np.ndarray,
    exists: np.ndarray,
    status: np.ndarray,
    route: np.ndarray,
    cruise: np.ndarray,
    scheduled: np.ndarray,
    release: np.ndarray,
    s: np.ndarray,
    v: np.ndarray,
    target: np.ndarray,
    xy: np.ndarray,
    depart: np.ndarray,
    arrive: np.ndarray,
    alerts: np.ndarray,
    commands: np.ndarray,
    collide: np.ndarray,
    mark: np.ndarray,
    f_route: np.ndarray,
    f_cruise: np.ndarray,
    f_scheduled: np.ndarray,
    f_release: np.ndarray,
    vertices: np.ndarray,
) -> int:
    """Fill the slots just given a flight (occupied, not yet ``exists``) from the ledger
    (``f_*``), as a waiting flight at its origin; returns the most occupied slots of an
    episode."""
    batch, cap = slot_flight.shape
    most = 0
    for b in range(batch):
        busy = 0
        for n in range(cap):
            f = slot_flight[b, n]
            if f < 0:
                continue
            busy += 1
            if exists[b, n]:
                continue
            r = f_route[b, f]
            exists[b, n] = True
            status[b, n] = WAITING
            route[b, n] = r
            cruise[b, n] = f_cruise[b, f]
            scheduled[b, n] = f_scheduled[b, f]
            release[b, n] = f_release[b, f]
            s[b, n] = 0.0
            v[b, n] = f_cruise[b, f]
            target[b, n] = f_cruise[b, f]
            xy[b, n, 0] = vertices[r, 0, 0]
            xy[b, n, 1] = vertices[r, 0, 1]
            depart[b, n] = np.nan
            arrive[b, n] = np.nan
            collide[b, n] = np.nan
            mark[b, n] = np.nan
            alerts[b, n] = 0
            commands[b, n] = 0
        most = max(most, busy)
    return most


@_jit
def _retire(
    everything: bool,
    slot_flight: np.ndarray,
    exists: np.ndarray,
    status: np.ndarray,
    floats: np.ndarray,
    ints: np.ndarray,
    xy: np.ndarray,
    f_status: np.ndarray,
    f_floats: np.ndarray,
    f_ints: np.ndarray,
    f_xy: np.ndarray,
) -> None:
    """Copy each leaving flight's slot fields to its ledger row (``f_*``) and free the slot;
    with ``everything`` copy every occupied slot and free none (the end of the run).

    ``floats`` / ``ints`` stack the float and integer fields of :data:`_FLOATS` / :data:`_INTS`
    as (fields, batch, slots) views; ``f_floats`` / ``f_ints`` the ledger's, (fields, batch, F).
    """
    batch, cap = slot_flight.shape
    for b in range(batch):
        for n in range(cap):
            f = slot_flight[b, n]
            if f < 0 or not (everything or status[b, n] == ARRIVED):
                continue
            f_status[b, f] = status[b, n]
            for k in range(floats.shape[0]):
                f_floats[k, b, f] = floats[k, b, n]
            for k in range(ints.shape[0]):
                f_ints[k, b, f] = ints[k, b, n]
            f_xy[b, f, 0] = xy[b, n, 0]
            f_xy[b, f, 1] = xy[b, n, 1]
            if not everything:
                slot_flight[b, n] = -1
                exists[b, n] = False


class SlotPool:
    """Slots for the aircraft in the air, fed from a per-flight ledger.

    Args:
        ledger: every flight of the batch, (batch, n_flights), as
            :meth:`Simulator._initial_state` builds it; outcomes are written into it.
        vertices_m: route vertices (n_routes, k_max, 2) [m], for the origin of a departure.
        capacity: initial slots per episode.
    """

    def __init__(self, ledger: TrafficState, vertices_m: np.ndarray, capacity: int = 64) -> None:
        self.ledger = ledger
        self._vertices = vertices_m
        batch, n_flights = ledger.shape
        n_queue = ledger.exists.sum(axis=1)
        # Flights in release order (stable: equal releases in flight order), padding last.
        key = np.where(ledger.exists, ledger.release_s, np.inf)
        self._queue = np.argsort(key, axis=1, kind="stable").astype(np.int64)  # (batch, F)
        self._n_queue = n_queue.astype(np.int64)  # (batch,)
        self._next = np.zeros(batch, dtype=np.int64)  # (batch,) next queued flight
        self.flight = np.full((batch, 0), -1, dtype=np.int64)
        """Flight index held by each slot, -1 when free, (batch, capacity)."""
        self._ledger_floats, self._ledger_ints = _stacked(ledger)
        self.state = _slot_state(ledger, 0)
        """The slots' traffic state, (batch, capacity)."""
        self._slot_floats, self._slot_ints = _stacked(self.state)
        self.peak = 0
        """The most slots used in one step by an episode."""
        self.grow(min(max(capacity, 1), max(n_flights, 1)))

    @property
    def queued(self) -> int:
        """Flights of the batch not yet admitted."""
        return int((self._n_queue - self._next).sum())

    def grow(self, capacity: int) -> None:
        """Enlarge to ``capacity`` slots per episode (contents kept)."""
        old = self.flight.shape[1]
        if capacity <= old:
            return
        bigger = _slot_state(self.ledger, capacity)
        for name in (*_COPIED, "exists", "route", "cruise_mps", "scheduled_s", "release_s"):
            getattr(bigger, name)[:, :old] = getattr(self.state, name)
        flight = np.full((len(self.flight), capacity), -1, dtype=np.int64)
        flight[:, :old] = self.flight
        self.state, self.flight = bigger, flight
        self._slot_floats, self._slot_ints = _stacked(bigger)

    def admit(self, t_s: float, dt_s: float) -> bool:
        """Seat the flights departing in [t, t + dt]; True if the slots had to grow (the
        caller's step buffers must follow :attr:`state`)."""
        grew = False
        while need := _admit(
            t_s, dt_s, self._queue, self._n_queue, self._next, self.ledger.release_s, self.flight
        ):
            self.grow(max(need, 2 * self.flight.shape[1]))
            grew = True
        st, lg = self.state, self.ledger
        most = _seat(
            self.flight,
            st.exists,
            st.status,
            st.route,
            st.cruise_mps,
            st.scheduled_s,
            st.release_s,
            st.s_m,
            st.speed_mps,
            st.target_mps,
            st.xy_m,
            st.depart_s,
            st.arrive_s,
            st.alerts,
            st.commands,
            st.collide_s,
            st.mark_s,
            lg.route,
            lg.cruise_mps,
            lg.scheduled_s,
            lg.release_s,
            self._vertices,
        )
        self.peak = max(self.peak, most)
        return grew

    def retire(self, everything: bool = False) -> None:
        """Copy the outcome of every flight that has left its slot to the ledger and free the
        slot (every occupied slot if ``everything``: the end of the run)."""
        st, lg = self.state, self.ledger
        _retire(
            everything,
            self.flight,
            st.exists,
            st.status,
            self._slot_floats,
            self._slot_ints,
            st.xy_m,
            lg.status,
            self._ledger_floats,
            self._ledger_ints,
            lg.xy_m,
        )


def _stacked(state: TrafficState) -> tuple[np.ndarray, np.ndarray]:
    """Stack the :data:`_FLOATS` and :data:`_INTS` fields of ``state`` into two arrays,
    (fields, batch, n), and make the fields views of them, so one kernel argument reaches
    them all."""
    stacks = []
    for names in (_FLOATS, _INTS):
        stack = np.stack([getattr(state, name) for name in names])
        for k, name in enumerate(names):
            setattr(state, name, stack[k])
        stacks.append(stack)
    return stacks[0], stacks[1]


def _slot_state(ledger: TrafficState, capacity: int) -> TrafficState:
    """Empty slots (no flight, status ARRIVED) shaped like ``ledger``'s arrays."""
    batch = ledger.shape[0]
    shape = (batch, capacity)
    return TrafficState(
        exists=np.zeros(shape, dtype=bool),
        route=np.zeros(shape, dtype=np.int64),
        cruise_mps=np.ones(shape),
        scheduled_s=np.full(shape, np.inf),
        release_s=np.full(shape, np.inf),
        status=np.full(shape, ARRIVED, dtype=np.int8),
        s_m=np.zeros(shape),
        speed_mps=np.ones(shape),
        target_mps=np.ones(shape),
        xy_m=np.zeros((*shape, 2)),
        depart_s=np.full(shape, np.nan),
        arrive_s=np.full(shape, np.nan),
        alerts=np.zeros(shape, dtype=np.int64),
        commands=np.zeros(shape, dtype=np.int64),
        collide_s=np.full(shape, np.nan),
        mark_s=np.full(shape, np.nan),
    )

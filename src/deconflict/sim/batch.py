"""A batch of episodes in flight: its state, clock, separation monitor and recordings, and
the result it gives (:class:`SimResult`). :class:`~deconflict.sim.simulator.Simulator` makes
one per batch."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from deconflict.sim.broadphase import sparse_collision_kernel
from deconflict.sim.config import SimConfig
from deconflict.sim.kernel import collision_kernel, truncate_paths
from deconflict.sim.routes import RouteTable
from deconflict.sim.separation import (
    _BROAD_PHASE_SLACK_M,
    DenseSeparationMonitor,
    SeparationMonitor,
    StepPaths,
)
from deconflict.sim.slots import SlotPool
from deconflict.sim.state import ARRIVED, Controls, Episode, TrafficState


@dataclass(frozen=True)
class Trajectories:
    """Recorded states, one row per step boundary (t = 0, dt, 2dt, ...)."""

    t_s: np.ndarray
    """Times, shape (n_t,) [s]."""
    xy_m: np.ndarray
    """Positions, shape (n_t, batch, n_max, 2) [m], float32, NaN when not airborne."""
    speed_mps: np.ndarray
    """Speeds, shape (n_t, batch, n_max) [m/s], float32, NaN when not airborne."""


@dataclass(frozen=True)
class SimResult:
    """Everything a batch of episodes produced."""

    episodes: tuple[Episode, ...]
    """The inputs, in batch order."""
    state: TrafficState
    """Final state (departure/arrival times, alerts per flight)."""
    events: dict[str, np.ndarray]
    """Separation-event log columns (see :class:`SeparationMonitor`)."""
    config: SimConfig
    """Settings used."""
    steps: int
    """Integration steps run."""
    end_s: float
    """Simulated time at the end [s]."""
    route_length_m: np.ndarray = field(repr=False)
    """Route length per flight, (batch, n_max) [m]."""
    airborne_steps: int = 0
    """Aircraft-steps flown (a flight airborne for any part of a step counts once)."""
    trajectories: Trajectories | None = None
    """Recorded states when ``config.record_trajectories``."""
    samples_1s: np.ndarray | None = None
    """Pairs inside (LoWC, NMAC, MAC) summed over whole-second instants, (batch, 3)."""
    samples_decision: np.ndarray | None = None
    """Pairs inside (LoWC, NMAC, MAC) summed over decision instants, (batch, 3)."""
    slots: int = 0
    """Slots per episode the simulation used: the most flights in the air in one step with
    reused slots, the flights per episode without."""


PAIR_STATES: dict[
    str, tuple[type[SeparationMonitor] | type[DenseSeparationMonitor], Callable[..., np.ndarray]]
] = {
    "sparse": (SeparationMonitor, sparse_collision_kernel),
    "dense": (DenseSeparationMonitor, collision_kernel),
}
"""Pair-state kernels: the grid broad phase with state for open encounters only, and the
earlier all-pairs kernels (state for every pair of slots, O(n²) memory). Both give the same
events (``tests/sim/test_sparse.py``)."""


class Stepper(Protocol):
    """What a running batch needs of its simulator (met by
    :class:`~deconflict.sim.simulator.Simulator`; a protocol, since the simulator module
    imports this one)."""

    config: SimConfig
    routes: RouteTable

    def pair_state(self, n_flights: int) -> str:
        """The key of :data:`PAIR_STATES` for episodes of up to ``n_flights`` flights."""
        ...

    def _advance(self, t: float, state: TrafficState, paths: StepPaths) -> tuple[int, int]: ...

    def _apply(self, controls: Controls, state: TrafficState) -> None: ...


class RunningBatch:
    """A batch of episodes in flight: its state, clock, separation monitor and recordings.

    Without a ``pool``, :attr:`state` holds every flight (slot n is flight n). With one
    (:class:`~deconflict.sim.slots.SlotPool`), :attr:`state` holds the slots in the air,
    :attr:`flight` says which flight each holds, and the result's state is the pool's
    per-flight ledger, so the output tables are the same either way.
    """

    def __init__(
        self,
        simulator: Stepper,
        episodes: Sequence[Episode],
        state: TrafficState,
        pool: SlotPool | None = None,
    ) -> None:
        self.simulator = simulator
        self.episodes = tuple(episodes)
        self._pool = pool
        self._ledger = state
        """Every flight, (batch, n_flights): the simulated state itself without a pool."""
        cfg = simulator.config
        monitor, self._collision_kernel = PAIR_STATES[simulator.pair_state(state.shape[1])]
        self.monitor: SeparationMonitor | DenseSeparationMonitor
        self.monitor = monitor(*state.shape, cfg.thresholds_m, cfg.dt_s, cfg.steps_per_decision)
        self._bind(pool.state if pool is not None else state)
        self._record: list[tuple[np.ndarray, np.ndarray]] = []
        self._max_steps = int(np.ceil(cfg.max_duration_s / cfg.dt_s))
        self.steps = 0
        """Integration steps done."""
        self.airborne_steps = 0
        """Aircraft-steps flown so far."""
        self._remaining = int(np.count_nonzero(state.exists & (state.status != ARRIVED)))

    def _bind(self, state: TrafficState) -> None:
        """Simulate ``state`` (slots): step buffers of its shape, and its slot -> flight map."""
        self.state = state
        self._paths = StepPaths.empty(*state.shape)
        self._paths.p_end = state.xy_m  # the kernel leaves each flight's path end in state.xy_m
        if self._pool is None:
            self._flight = np.broadcast_to(np.arange(state.shape[1]), state.shape)

    @property
    def paths(self) -> StepPaths:
        """Every slot's path in the last step (entries of inactive slots are stale)."""
        return self._paths

    @property
    def flight(self) -> np.ndarray:
        """Flight index held by each slot in the last step, (batch, n_slots)."""
        return self._flight

    @property
    def t_s(self) -> float:
        """Current simulated time [s]."""
        return self.steps * self.simulator.config.dt_s

    @property
    def at_decision(self) -> bool:
        """The current time is a decision instant."""
        return self.steps % self.simulator.config.steps_per_decision == 0

    @property
    def done(self) -> bool:
        """Every flight has arrived, or the time limit is reached."""
        return self._remaining == 0 or self.steps >= self._max_steps

    def ended_encounters(self, level: int) -> np.ndarray:
        """Flights with an encounter at ``level`` (an index of the thresholds: 0 LoWC, 1 NMAC,
        2 MAC) that ended since the last call, (batch, n_flights) [bool]: without reused slots
        (every batch with hooks), the state's own shape. With one call per decision instant,
        these are the flights that were inside the threshold at some time in the interval
        just flown and are outside it now."""
        b, i, j = self.monitor.take_ended(level)
        out = np.zeros(self._ledger.shape, dtype=bool)
        out[b, i] = True
        out[b, j] = True
        return out

    def apply(self, controls: Controls) -> None:
        """Apply a decision's controls (speed targets, releases) to the state."""
        self.simulator._apply(controls, self.state)

    def step(self) -> None:
        """Advance one integration step (exact separation included)."""
        if self.simulator.config.record_trajectories:
            self._record.append(_snapshot(self.state))
        t = self.t_s
        pool = self._pool
        if pool is not None:
            if pool.admit(t, self.simulator.config.dt_s):
                self._bind(pool.state)
            self._flight = pool.flight
        flying, self._remaining = self.simulator._advance(t, self.state, self._paths)
        self.airborne_steps += flying
        monitor = self.monitor
        if isinstance(monitor, SeparationMonitor):  # one grid for both passes
            cand = monitor.candidates(self._paths)
            if self.simulator.config.on_mac != "continue":
                self._collide(t, cand)
            monitor.update(self.steps, t, self._paths, self._flight, cand)
        else:
            if self.simulator.config.on_mac != "continue":
                self._collide(t, None)
            monitor.update(self.steps, t, self._paths, self._flight)
        if pool is not None:
            pool.retire()
            self._remaining += pool.queued
        self.steps += 1

    def _collide(self, t: float, candidates: np.ndarray | None) -> None:
        """End the flights that collide in the step (see :func:`remove_collisions`)."""
        self._remaining -= remove_collisions(
            self.simulator.config,
            self._paths,
            self.state,
            t,
            self._flight,
            candidates,
            self._collision_kernel,
        )

    def step_to_next_decision(self) -> None:
        """Advance until the next decision instant (or the end)."""
        self.step()
        while not self.done and not self.at_decision:
            self.step()

    def finish(self) -> SimResult:
        """Close the event log and return the result."""
        cfg = self.simulator.config
        if cfg.record_trajectories:
            self._record.append(_snapshot(self.state))
        if self._pool is not None:
            self._pool.retire(everything=True)
        events = self.monitor.close(self.steps - 1)
        trajectories = None
        if self._record:
            trajectories = Trajectories(
                t_s=np.arange(len(self._record)) * cfg.dt_s,
                xy_m=np.stack([r[0] for r in self._record]),
                speed_mps=np.stack([r[1] for r in self._record]),
            )
        return SimResult(
            episodes=self.episodes,
            state=self._ledger,
            events=events,
            config=cfg,
            steps=self.steps,
            end_s=self.t_s,
            route_length_m=self.simulator.routes.length_m[self._ledger.route],
            airborne_steps=self.airborne_steps,
            trajectories=trajectories,
            samples_1s=self.monitor.samples_1s,
            samples_decision=self.monitor.samples_decision,
            slots=self._pool.peak if self._pool is not None else self.state.shape[1],
        )


def _snapshot(state: TrafficState) -> tuple[np.ndarray, np.ndarray]:
    air = state.airborne
    xy = np.where(air[..., None], state.xy_m, np.nan).astype(np.float32)
    v = np.where(air, state.speed_mps, np.nan).astype(np.float32)
    return xy, v


def remove_collisions(
    cfg: SimConfig,
    paths: StepPaths,
    st: TrafficState,
    t: float,
    flight: np.ndarray | None = None,
    candidates: np.ndarray | None = None,
    kernel: Callable[..., np.ndarray] = collision_kernel,
) -> int:
    """End the flights that collide in the step starting at ``t`` [s], as ``cfg.on_mac`` says;
    returns how many of them were to stay airborne past the step.

    Collisions are taken in time order; one involving a flight already removed earlier in the
    step never happens. Removed flights take the ARRIVED status (they have left the
    simulation) with ``collide_s`` set and no arrival time, and their paths in ``paths`` end at
    the collision instant. ``flight`` (batch, n_slots) maps slots to flight indices (None: one
    slot per flight); ``candidates`` are the sparse kernel's pairs of the step, for
    ``kernel`` = :func:`~deconflict.sim.broadphase.sparse_collision_kernel` (None with the
    dense :func:`~deconflict.sim.kernel.collision_kernel`). Shared by the simulator and the
    BlueSky driver (:mod:`deconflict.bluesky.driver`), which fills ``paths`` from BlueSky's
    samples.
    """
    if flight is None:
        flight = np.broadcast_to(np.arange(paths.active.shape[1]), paths.active.shape)
    near = (paths.active,) if candidates is None else (candidates,)
    hits = kernel(
        cfg.mac_m,
        _BROAD_PHASE_SLACK_M,
        *near,
        paths.t_start,
        paths.t_kink,
        paths.t_end,
        paths.p_start,
        paths.p_kink,
        paths.p_end,
        paths.flown_m,
    )
    if not len(hits):
        return 0
    removed: dict[tuple[int, int], float] = {}
    hb, hi, hj = (hits[:, k].astype(np.int64) for k in range(3))
    fi, fj = flight[hb, hi], flight[hb, hj]
    # Time order; ties by flight pair, as with one slot per flight.
    order = np.lexsort((np.maximum(fi, fj), np.minimum(fi, fj), hits[:, 3], hb))
    for b, i, j, tc in hits[order]:
        pair = ((int(b), int(i)), (int(b), int(j)))
        if any(removed.get(f, np.inf) < tc for f in pair):
            continue  # one of the two had already collided with another aircraft
        victims: tuple[tuple[int, int], ...]
        if cfg.on_mac == "remove-both":
            victims = pair
        else:
            f0, f1 = (int(flight[p]) for p in pair)
            later = (st.depart_s[pair[1]], f1) > (st.depart_s[pair[0]], f0)
            victims = (pair[1],) if later else (pair[0],)
        for v in victims:
            removed[v] = min(removed.get(v, np.inf), float(tc))
    rows = np.array(list(removed), dtype=np.int64)
    t_cut = np.array(list(removed.values()))
    b, n = rows[:, 0], rows[:, 1]
    staying = int(np.count_nonzero(paths.stays[b, n]))
    truncate_paths(
        rows,
        t_cut,
        paths.t_start,
        paths.t_kink,
        paths.t_end,
        paths.p_start,
        paths.p_kink,
        paths.p_end,
        paths.stays,
    )
    st.status[b, n] = ARRIVED
    st.arrive_s[b, n] = np.nan
    st.collide_s[b, n] = t + paths.t_end[b, n]
    late_mark = st.mark_s[b, n] > st.collide_s[b, n]
    st.mark_s[b[late_mark], n[late_mark]] = np.nan
    return staying

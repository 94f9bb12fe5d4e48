"""The batched simulator: many episodes of aircraft on route networks, stepped together."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from deconflict.airspace.network import Network
from deconflict.errors import InputError
from deconflict.sim.broadphase import sparse_collision_kernel
from deconflict.sim.config import ON_MAC_MODES, SimConfig  # noqa: F401  (re-exported)
from deconflict.sim.kernel import advance_kernel, collision_kernel, truncate_paths
from deconflict.sim.memory import check_flight_memory
from deconflict.sim.routes import RouteTable
from deconflict.sim.separation import (
    _BROAD_PHASE_SLACK_M,
    DenseSeparationMonitor,
    SeparationMonitor,
    StepPaths,
)
from deconflict.sim.slots import SlotPool
from deconflict.sim.state import (  # Episode: re-exported, it lived here
    ARRIVED,
    WAITING,
    Controls,
    DecisionHook,
    Episode,
    TrafficState,
)
from deconflict.units import KT_TO_MPS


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


REUSE_MIN_FLIGHTS = 256
"""``run`` reuses slots (:mod:`deconflict.sim.slots`) from this many flights per episode on;
below it one slot per flight costs less than seating and retiring flights every step."""


PAIR_STATES: dict[
    str, tuple[type[SeparationMonitor] | type[DenseSeparationMonitor], Callable[..., np.ndarray]]
] = {
    "sparse": (SeparationMonitor, sparse_collision_kernel),
    "dense": (DenseSeparationMonitor, collision_kernel),
}
"""Pair-state kernels: the grid broad phase with state for open encounters only, and the
earlier all-pairs kernels (state for every pair of slots, O(n²) memory). Both give the same
events (``tests/sim/test_sparse.py``)."""

DENSE_MAX_FLIGHTS = 64
"""``pairs="auto"`` uses the dense kernels up to this many flights per episode: there its
pair state is small (64 flights: 2,016 pairs, 150 kB per episode) and it is about 10 %
faster than merging the sparse state every step (icm-paper-v1, batch 64,
``benchmarks/city_scale.py``); above it the sparse kernels."""


class Simulator:
    """Steps a batch of episodes on one network; owns its state, clock and event log.

    ``pairs`` picks the pair-state kernels (:data:`PAIR_STATES`, or ``"auto"``: dense up to
    :data:`DENSE_MAX_FLIGHTS` flights per episode, sparse above).
    """

    def __init__(
        self, network: Network, config: SimConfig | None = None, pairs: str = "auto"
    ) -> None:
        if pairs != "auto" and pairs not in PAIR_STATES:
            raise ValueError(f"pairs must be auto, {', '.join(PAIR_STATES)} (got {pairs!r})")
        self.pairs = pairs
        self.network = network
        self.config = config or SimConfig()
        self.routes = RouteTable.from_network(network)
        self.paper_hours_end_m = self.routes.paper_hours_end_m(self.config.paper_hours_margin_m)
        reach = network.aircraft.max_speed_mps * self.config.dt_s
        if network.min_leg_length_m <= reach:
            raise InputError(
                f"network '{network.name}' has a leg of {network.min_leg_length_m:.0f} m, "
                f"not longer "
                f"than one step at maximum speed ({reach:.0f} m): use a smaller dt_s"
            )

    def run(
        self,
        episodes: Sequence[Episode],
        hooks: Sequence[DecisionHook] = (),
        reuse_slots: bool | None = None,
    ) -> SimResult:
        """Simulate ``episodes`` together until every flight has arrived (or the time limit).

        At every decision instant each hook sees the state and its controls are applied.
        ``reuse_slots`` (None: from :data:`REUSE_MIN_FLIGHTS` flights per episode on, when
        there are no hooks and no recorded trajectories) flies the airborne aircraft in
        reused slots (:class:`~deconflict.sim.slots.SlotPool`); the result is the same.
        Hooks see, and may re-time, waiting flights, so they need one slot per flight.
        """
        n_flights = max((len(e.schedule) for e in episodes), default=0)
        plain = not hooks and not self.config.record_trajectories
        plain &= self.pair_state(n_flights) == "sparse"
        if reuse_slots is None:
            reuse_slots = plain and n_flights >= REUSE_MIN_FLIGHTS
        elif reuse_slots and not plain:
            raise ValueError("reused slots need no hooks, no trajectories and sparse pairs")
        if reuse_slots:
            if not episodes:
                raise InputError("no episodes to simulate")
            ledger = self._initial_state(episodes, slots=False)
            batch = RunningBatch(self, episodes, ledger, SlotPool(ledger, self.routes.vertices_m))
        else:
            batch = self.start(episodes)
        while not batch.done:
            if batch.at_decision:
                for hook in hooks:
                    controls = hook(batch.t_s, batch.state)
                    if controls is not None:
                        batch.apply(controls)
            batch.step()
        return batch.finish()

    def pair_state(self, n_flights: int) -> str:
        """The pair-state kernels (a key of :data:`PAIR_STATES`) for episodes of up to
        ``n_flights`` flights."""
        if self.pairs != "auto":
            return self.pairs
        return "dense" if n_flights <= DENSE_MAX_FLIGHTS else "sparse"

    def start(self, episodes: Sequence[Episode]) -> RunningBatch:
        """Begin a batch that the caller steps itself (environments, training loops)."""
        if not episodes:
            raise InputError("no episodes to simulate")
        return RunningBatch(self, episodes, self._initial_state(episodes))

    def _initial_state(self, episodes: Sequence[Episode], slots: bool = True) -> TrafficState:
        """Every flight of ``episodes``, waiting, (batch, most flights); ``slots``: it will be
        simulated in place (step buffers too), else it is a :class:`SlotPool`'s ledger."""
        batch = len(episodes)
        n_max = max(len(e.schedule) for e in episodes)
        if n_max == 0:
            raise InputError("every episode is empty: the demand has no flights")
        check_flight_memory(batch, n_max, slots)
        exists = np.zeros((batch, n_max), dtype=bool)
        route = np.zeros((batch, n_max), dtype=np.int64)
        cruise = np.ones((batch, n_max))
        scheduled = np.full((batch, n_max), np.inf)
        release = np.full((batch, n_max), np.inf)
        for b, ep in enumerate(episodes):
            n = len(ep.schedule)
            if ep.schedule.cruise_speed_mps is None:
                raise ValueError("Episode schedules must carry cruise speeds")
            if len(ep.release_s) != n:
                raise ValueError("release_s must have one entry per flight")
            if n and np.any(ep.release_s < ep.schedule.scheduled_departure_s - 1e-9):
                raise ValueError("a release time lies before its scheduled departure")
            exists[b, :n] = True
            route[b, :n] = ep.schedule.route
            cruise[b, :n] = ep.schedule.cruise_speed_mps
            scheduled[b, :n] = ep.schedule.scheduled_departure_s
            release[b, :n] = ep.release_s
        shape = (batch, n_max)
        return TrafficState(
            exists=exists,
            route=route,
            cruise_mps=cruise,
            scheduled_s=scheduled,
            release_s=release,
            status=np.where(exists, WAITING, ARRIVED).astype(np.int8),
            s_m=np.zeros(shape),
            speed_mps=cruise.copy(),
            target_mps=cruise.copy(),
            xy_m=self.routes.vertices_m[route, 0].copy(),
            depart_s=np.full(shape, np.nan),
            arrive_s=np.full(shape, np.nan),
            alerts=np.zeros(shape, dtype=np.int64),
            commands=np.zeros(shape, dtype=np.int64),
            collide_s=np.full(shape, np.nan),
            mark_s=np.full(shape, np.nan),
        )

    def _apply(self, controls: Controls, state: TrafficState) -> None:
        """Apply a hook's controls: speed targets to airborne flights, releases to waiting ones."""
        ac = self.network.aircraft
        if controls.target_speed_mps is not None:
            new = np.clip(controls.target_speed_mps, ac.min_speed_mps, ac.max_speed_mps)
            given = state.airborne & ~np.isnan(new)
            change = state.airborne & speed_changed(new, state.target_mps)
            state.alerts += change
            state.target_mps = np.where(change, new, state.target_mps)
            if controls.commands is None:
                now_kt = np.round(state.speed_mps / KT_TO_MPS)
                state.commands += given & (np.abs(new / KT_TO_MPS - now_kt) > 1e-6)
        if controls.commands is not None:
            state.commands += np.where(state.airborne, controls.commands, 0)
        if controls.release_s is not None:
            new_rel = np.maximum(controls.release_s, state.scheduled_s)
            upd = (state.status == WAITING) & ~np.isnan(new_rel)
            state.release_s = np.where(upd, new_rel, state.release_s)

    def _advance(self, t: float, state: TrafficState, paths: StepPaths) -> tuple[int, int]:
        """Move every flight through [t, t + dt], filling ``paths``.

        Returns (flights airborne during the step, flights not yet arrived after it).
        """
        routes = self.routes
        return advance_kernel(
            t,
            self.config.dt_s,
            self.network.aircraft.acceleration_mps2,
            state.status,
            state.release_s,
            state.route,
            state.cruise_mps,
            state.s_m,
            state.speed_mps,
            state.target_mps,
            state.xy_m,
            state.depart_s,
            state.arrive_s,
            routes.vertices_m,
            routes.cumulative_m,
            routes.length_m,
            routes.n_legs,
            self.paper_hours_end_m,
            state.mark_s,
            paths.active,
            paths.t_start,
            paths.t_kink,
            paths.t_end,
            paths.p_start,
            paths.p_kink,
            paths.flown_m,
            paths.stays,
        )


class RunningBatch:
    """A batch of episodes in flight: its state, clock, separation monitor and recordings."""

    def __init__(
        self,
        simulator: Simulator,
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
        """End the flights that collide in the step at the collision instant (``on_mac``).

        Collisions are taken in time order; one involving a flight already removed
        earlier in the step never happens. Removed flights take the ARRIVED status
        (they have left the simulation) with ``collide_s`` set and no arrival time.
        ``candidates``: the sparse kernels' pairs of the step (None: the dense kernel).
        """
        cfg, paths, st = self.simulator.config, self._paths, self.state
        near = (paths.active,) if candidates is None else (candidates,)
        hits = self._collision_kernel(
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
            return
        removed: dict[tuple[int, int], float] = {}
        hb, hi, hj = (hits[:, k].astype(np.int64) for k in range(3))
        fi, fj = self._flight[hb, hi], self._flight[hb, hj]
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
                f0, f1 = (int(self._flight[p]) for p in pair)
                later = (st.depart_s[pair[1]], f1) > (st.depart_s[pair[0]], f0)
                victims = (pair[1],) if later else (pair[0],)
            for v in victims:
                removed[v] = min(removed.get(v, np.inf), float(tc))
        rows = np.array(list(removed), dtype=np.int64)
        t_cut = np.array(list(removed.values()))
        b, n = rows[:, 0], rows[:, 1]
        self._remaining -= int(np.count_nonzero(paths.stays[b, n]))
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


def speed_changed(new_mps: np.ndarray, target_mps: np.ndarray) -> np.ndarray:
    """Where a commanded speed differs from the one commanded now; NaN (keep) never does.

    The one definition of a changed command: the simulator counts each as an alert, and the
    learner pays the action penalty for each.

    Args:
        new_mps: commanded speeds, NaN where none is given, (batch, n_max) [m/s].
        target_mps: speeds commanded now, (batch, n_max) [m/s].

    Returns:
        (batch, n_max) [bool].
    """
    return ~np.isnan(new_mps) & (np.abs(new_mps - target_mps) > 1e-9)


def _snapshot(state: TrafficState) -> tuple[np.ndarray, np.ndarray]:
    air = state.airborne
    xy = np.where(air[..., None], state.xy_m, np.nan).astype(np.float32)
    v = np.where(air, state.speed_mps, np.nan).astype(np.float32)
    return xy, v

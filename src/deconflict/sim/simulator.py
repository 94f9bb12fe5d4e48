"""The batched simulator: many episodes of aircraft on route networks, stepped together."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from deconflict.airspace.network import Network
from deconflict.errors import InputError
from deconflict.sim.batch import (  # SimResult, Trajectories: re-exported, they lived here
    PAIR_STATES,
    RunningBatch,
    SimResult,
    Trajectories,
)
from deconflict.sim.config import ON_MAC_MODES, SimConfig  # noqa: F401  (re-exported)
from deconflict.sim.kernel import advance_kernel
from deconflict.sim.memory import check_flight_memory
from deconflict.sim.routes import RouteTable
from deconflict.sim.separation import StepPaths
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

__all__ = [
    "DENSE_MAX_FLIGHTS",
    "REUSE_MIN_FLIGHTS",
    "RunningBatch",
    "SimConfig",
    "SimResult",
    "Simulator",
    "Trajectories",
    "speed_changed",
]

REUSE_MIN_FLIGHTS = 256
"""``run`` reuses slots (:mod:`deconflict.sim.slots`) from this many flights per episode on;
below it one slot per flight costs less than seating and retiring flights every step."""


DENSE_MAX_FLIGHTS = 64
"""``pairs="auto"`` uses the dense kernels up to this many flights per episode, the sparse
ones above. Dense pair state is small there (64 flights: 2,016 pairs, 150 kB per episode)
and the sparse kernels' fixed cost per step does not pay: ``benchmarks/city_scale.py``
measured them at 0.56-0.60× the dense ones with 48 flights on ``dfw-city-v1`` and 1.03-1.12× on
``icm-paper-v1`` (30 flights, batch 64), 7-8× at 1,000 airborne (4,591 flights)."""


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

"""Fly episodes inside BlueSky, with our tactical policies, and measure them our way.

:func:`fly_episode` flies one :class:`~deconflict.sim.state.Episode` in BlueSky's detached
simulation. BlueSky moves the aircraft (its autopilot, LNAV fly-by turns, OpenAP EC135
performance, its own time step); this driver only

* creates each flight at the first BlueSky step at or after its release, placed where it
  would be by then along its first leg (so a step of 1 s does not delay take-offs by up to
  1 s), with the commands of :mod:`deconflict.bluesky.scn`;
* at every decision instant, builds a :class:`~deconflict.sim.state.TrafficState` from
  BlueSky's traffic arrays (position, true airspeed, arc length along the route from the
  active waypoint), calls the same decision hooks as our simulator (rule or marl policy,
  built by :func:`deconflict.methods.make_hook_factory`) and sends each changed commanded
  speed as an ``SPD`` command; alerts and commands are counted by the simulator's own
  bookkeeping (:meth:`~deconflict.sim.simulator.Simulator._apply`);
* ends a flight when it passes its destination (arrival time interpolated inside the step)
  and deletes it, and applies the MAC rule of the simulation settings
  (:func:`~deconflict.sim.batch.remove_collisions`);
* feeds every step's motion, straight between BlueSky's samples, to our exact
  :class:`~deconflict.sim.separation.SeparationMonitor`.

The result is a :class:`~deconflict.sim.simulator.SimResult`, so the metric tables of
:mod:`deconflict.metrics.tables` count BlueSky's trajectories exactly as they count ours.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from deconflict.airspace.network import Network
from deconflict.bluesky.geo import GeoFrame, tas_to_cas_mps
from deconflict.bluesky.scn import ScnSettings, acid, flight_lines, setup_lines
from deconflict.bluesky.session import Session
from deconflict.errors import InputError
from deconflict.sim.batch import remove_collisions
from deconflict.sim.config import SimConfig
from deconflict.sim.kernel import AIRBORNE, ARRIVED, WAITING
from deconflict.sim.separation import SeparationMonitor, StepPaths
from deconflict.sim.simulator import SimResult, Simulator
from deconflict.sim.state import DecisionHook, Episode
from deconflict.units import KT_TO_MPS

_EPS_S = 1e-9


@dataclass(frozen=True)
class BlueSkyOptions:
    """How BlueSky flies the episodes."""

    dt_s: float = 1.0
    """BlueSky's time step [s]; must divide the decision interval."""
    conflict_detection: bool = False
    """BlueSky's own conflict detection on (it only watches; costs time)."""
    altitude_ft: float = 400.0
    """Cruise altitude [ft]."""

    @property
    def scn(self) -> ScnSettings:
        """The matching ``.scn`` settings."""
        return ScnSettings(
            altitude_ft=self.altitude_ft,
            conflict_detection=self.conflict_detection,
            dt_s=self.dt_s,
        )


class BlueSkyEpisode:
    """One episode in flight in BlueSky: our mirror of its state, and its separation log."""

    def __init__(
        self,
        session: Session,
        simulator: Simulator,
        episode: Episode,
        frame: GeoFrame,
        options: BlueSkyOptions,
    ) -> None:
        cfg = simulator.config
        ratio = cfg.decision_interval_s / options.dt_s
        if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
            raise InputError(
                f"BlueSky step {options.dt_s:g} s must divide the decision interval "
                f"({cfg.decision_interval_s:g} s)"
            )
        self.session, self.simulator, self.frame, self.options = session, simulator, frame, options
        self.episode = episode
        self.dt_s = options.dt_s
        self.steps_per_decision = round(ratio)
        self.state = simulator._initial_state([episode])  # (1, n) mirror of BlueSky's traffic
        n = self.state.shape[1]
        self.monitor = SeparationMonitor(1, n, cfg.thresholds_m, self.dt_s, self.steps_per_decision)
        self._flight = np.arange(n)[None, :]  # (1, n): one slot per flight, never reused
        self.paths = StepPaths.empty(1, n)
        self.in_bluesky = np.zeros(0, dtype=np.int64)
        """Our slot of every BlueSky aircraft, in BlueSky's array order."""
        self.steps = 0
        self.airborne_steps = 0
        routes = simulator.routes
        self._ends = simulator.paper_hours_end_m[self.state.route[0]]  # (n,) [m]
        self._length = routes.length_m[self.state.route[0]]  # (n,) [m]
        setup = [ln.command for ln in setup_lines(options.scn) if not ln.command.startswith("DT ")]
        session.reset(options.dt_s, setup)  # the reset sets the step itself
        self._create(0.0, (self.state.status[0] == WAITING) & (self.state.release_s[0] <= _EPS_S))

    # ------------------------------------------------------------------ BlueSky side

    def _create(self, t_s: float, due: np.ndarray) -> None:
        """Create the flights ``due`` (n,) at time ``t_s``, each where it is by then."""
        st, slots = self.state, np.flatnonzero(due)
        if not slots.size:
            return
        start = (t_s - st.release_s[0, slots]) * st.cruise_mps[0, slots]  # (k,) [m]
        cas = tas_to_cas_mps(st.cruise_mps[0, slots], self.options.scn.altitude_m) / KT_TO_MPS
        lines: list[str] = []
        for k, slot in enumerate(slots):  # once per flight, not per step
            vertices = self.simulator.network.routes[int(st.route[0, slot])].xy_m
            made = flight_lines(
                acid(int(slot)),
                vertices,
                float(cas[k]),
                t_s,
                self.frame,
                self.options.scn,
                float(start[k]),
            )
            lines += [ln.command for ln in made[:-1]]  # arrival: ours, interpolated in the step
        self.session.command(*lines)
        self.in_bluesky = np.concatenate([self.in_bluesky, slots])
        st.status[0, slots] = AIRBORNE
        st.depart_s[0, slots] = st.release_s[0, slots]
        st.s_m[0, slots] = start
        st.speed_mps[0, slots] = st.cruise_mps[0, slots]

    def _delete(self, slots: np.ndarray) -> None:
        if slots.size:
            self.session.command(*[f"DEL {acid(int(s))}" for s in slots])
            self.in_bluesky = self.in_bluesky[~np.isin(self.in_bluesky, slots)]

    def _read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(slots, positions (k, 2) [m], true airspeeds (k,) [m/s], arc lengths (k,) [m])."""
        traf = self.session.bs.traf
        if traf.ntraf != len(self.in_bluesky):
            raise InputError(
                f"BlueSky holds {traf.ntraf} aircraft where the driver created "
                f"{len(self.in_bluesky)}: an aircraft was added or deleted behind its back"
            )
        slots = self.in_bluesky
        xy = self.frame.to_xy(np.asarray(traf.lat), np.asarray(traf.lon))
        wp = self.frame.to_xy(np.asarray(traf.actwp.lat), np.asarray(traf.actwp.lon))
        routes, r = self.simulator.routes, self.state.route[0, slots]
        # the active waypoint is one of the route's vertices: the nearest one
        gap = np.hypot(*(routes.vertices_m[r] - wp[:, None, :]).transpose(2, 0, 1))
        k = np.arange(gap.shape[1])[None, :]
        gap = np.where((k >= 1) & (k <= routes.n_legs[r][:, None]), gap, np.inf)
        leg = np.argmin(gap, axis=1) - 1
        start = routes.vertices_m[r, leg]
        along = np.einsum("kj,kj->k", xy - start, routes.direction[r, leg])
        return slots, xy, np.asarray(traf.tas, dtype=float), routes.cumulative_m[r, leg] + along

    # ------------------------------------------------------------------ stepping

    @property
    def t_s(self) -> float:
        """Simulated time [s]."""
        return self.steps * self.dt_s

    @property
    def done(self) -> bool:
        """Every flight has left, or the time limit is reached."""
        cfg = self.simulator.config
        left = not np.any(self.state.exists & (self.state.status != ARRIVED))
        return left or self.t_s >= cfg.max_duration_s - _EPS_S

    def decide(self, hooks: Sequence[DecisionHook]) -> None:
        """Call the hooks on BlueSky's state and send every changed commanded speed."""
        st = self.state
        before = st.target_mps.copy()
        for hook in hooks:
            controls = hook(self.t_s, st)
            if controls is not None:
                self.simulator._apply(controls, st)
        changed = np.flatnonzero(st.airborne[0] & (np.abs(st.target_mps[0] - before[0]) > 1e-9))
        if changed.size:
            cas = tas_to_cas_mps(st.target_mps[0, changed], self.options.scn.altitude_m)
            self.session.command(
                *[
                    f"SPD {acid(int(s))} {c / KT_TO_MPS:.4f}"
                    for s, c in zip(changed, cas, strict=True)
                ]
            )

    def sync(self) -> None:
        """Copy BlueSky's traffic into the mirror state (positions, speeds, arc lengths)."""
        slots, xy, tas, s = self._read()
        self.state.xy_m[0, slots] = xy
        self.state.speed_mps[0, slots] = tas
        self.state.s_m[0, slots] = s

    def step(self) -> None:
        """One BlueSky step; arrivals, releases, collisions and separation in it."""
        st, paths, t, dt = self.state, self.paths, self.t_s, self.dt_s
        p0 = st.xy_m[0].copy()
        s0 = st.s_m[0].copy()
        flying = st.airborne[0].copy()
        self.session.step()
        self.sync()
        p1, s1 = st.xy_m[0], st.s_m[0]
        arrived = flying & (s1 >= self._length - 1e-9)
        frac = np.ones(len(p1))
        moved = np.maximum(s1 - s0, 1e-12)
        frac[arrived] = np.clip((self._length - s0)[arrived] / moved[arrived], 0.0, 1.0)
        p_end = p0 + frac[:, None] * (p1 - p0)
        passed = flying & np.isnan(st.mark_s[0]) & (s1 >= self._ends - 1e-9)
        f_mark = np.clip((self._ends - s0) / moved, 0.0, 1.0)
        st.mark_s[0, passed] = t + f_mark[passed] * dt
        # flights released in (t, t + dt] start at the origin and are created at t + dt
        due = (st.status[0] == WAITING) & (st.release_s[0] <= t + dt + _EPS_S)
        paths.active[0] = flying | due
        paths.t_start[0] = np.where(due, np.clip(st.release_s[0] - t, 0.0, dt), 0.0)
        paths.t_end[0] = np.where(arrived, frac * dt, dt)
        paths.t_kink[0] = paths.t_end[0]
        origins = self.simulator.routes.vertices_m[st.route[0], 0]
        paths.p_start[0] = np.where(due[:, None], origins, p0)
        self._create(t + dt, due)
        new_pos = self.simulator.routes.position(st.route[0], st.s_m[0])
        paths.p_end[0] = np.where(due[:, None], new_pos, p_end)
        paths.p_kink[0] = paths.p_end[0]
        paths.flown_m[0] = np.hypot(*(paths.p_end[0] - paths.p_start[0]).T)
        paths.stays[0] = paths.active[0] & ~arrived
        st.xy_m[0, due] = new_pos[due]
        self.airborne_steps += int(np.count_nonzero(paths.active))
        st.status[0, arrived] = ARRIVED
        st.arrive_s[0, arrived] = t + frac[arrived] * dt
        st.s_m[0, arrived] = self._length[arrived]
        gone = arrived.copy()
        if self.simulator.config.on_mac != "continue":
            before = st.status[0] == ARRIVED
            remove_collisions(self.simulator.config, paths, st, t)
            gone |= (st.status[0] == ARRIVED) & ~before
        self._delete(np.flatnonzero(gone))
        self.monitor.update(self.steps, t, paths, self._flight)
        self.steps += 1

    def finish(self) -> SimResult:
        """Close the separation log; the episode as a one-episode result."""
        events = self.monitor.close(self.steps - 1)
        self._delete(self.in_bluesky.copy())
        return SimResult(
            episodes=(self.episode,),
            state=self.state,
            events=events,
            config=self.simulator.config,
            steps=self.steps,
            end_s=self.t_s,
            route_length_m=self.simulator.routes.length_m[self.state.route],
            airborne_steps=self.airborne_steps,
            samples_1s=self.monitor.samples_1s,
            samples_decision=self.monitor.samples_decision,
        )


def fly_episode(
    session: Session,
    network: Network,
    sim: SimConfig,
    episode: Episode,
    frame: GeoFrame,
    options: BlueSkyOptions,
    hooks: Sequence[DecisionHook] = (),
) -> SimResult:
    """Fly ``episode`` in BlueSky with ``hooks`` deciding every decision interval."""
    run = BlueSkyEpisode(session, Simulator(network, sim), episode, frame, options)
    run.sync()
    while not run.done:
        if run.steps % run.steps_per_decision == 0 and hooks:
            run.decide(hooks)
        run.step()
    return run.finish()

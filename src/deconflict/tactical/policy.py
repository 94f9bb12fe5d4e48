"""The tactical policy contract, and the decision hook that puts any policy in the simulator.

A :class:`TacticalPolicy` sees one :class:`Observation` of a whole batch (the
aircraft due for a decision, their own state and their intruders) and returns
one :class:`Advisory` per aircraft. :class:`PolicyHook` turns advisories into
commanded speeds: the simulator then clips them to the envelope, applies them
within the acceleration limit and counts every changed command as one alert,
so holding, or asking for a speed already commanded, is never an alert.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol

import numpy as np

from deconflict.airspace.network import AircraftPerformance
from deconflict.errors import InputError
from deconflict.sim.routes import RouteTable
from deconflict.sim.state import (
    Controls,
    DecisionHook,
    Episode,
    TrafficState,
    pack_airborne,
    unpack_airborne,
)
from deconflict.tactical.detection import IntruderDetector, Intruders

SPEED_CEILINGS = ("cruise", "max")
"""What +Δv speeds up toward: the flight's own cruise speed, or the envelope's maximum."""


class Advisory(IntEnum):
    """Speed advisory codes; the first three are the learned policy's actions {−Δv, 0, +Δv}."""

    SLOW_DOWN = 0
    """Command Δv less than now (not below the minimum speed)."""
    HOLD = 1
    """Keep the commanded speed (no alert)."""
    SPEED_UP = 2
    """Command Δv more than now (not above the speed ceiling)."""
    MINIMUM = 3
    """Command the minimum speed at once."""


@dataclass(frozen=True)
class Observation:
    """What a policy sees at a decision instant; per-aircraft arrays have shape (batch, n).

    From :class:`PolicyHook` the n columns are the airborne aircraft of each row packed in slot
    order (:func:`observe_airborne`), not the simulator's slots; intruder indices are columns
    of the same observation. A policy answers column by column and the hook puts the answers
    back in their slots."""

    t_s: float
    """Simulated time [s]."""
    due: np.ndarray
    """Aircraft due for a decision (airborne) [bool]; advisories elsewhere are ignored."""
    route: np.ndarray
    """Route index [int]."""
    distance_to_goal_m: np.ndarray
    """Remaining arc length to the destination [m]."""
    speed_mps: np.ndarray
    """Current speed [m/s]."""
    target_mps: np.ndarray
    """Commanded speed [m/s]."""
    cruise_mps: np.ndarray
    """The flight's cruise speed [m/s]."""
    heading_rad: np.ndarray
    """Track angle, clockwise from north [rad]."""
    xy_m: np.ndarray
    """Position, (batch, n_max, 2) [m]."""
    intruders: Intruders
    """Detected intruders, nearest first, (batch, n_max, k_max)."""


class TacticalPolicy(Protocol):
    """A tactical speed-advisory policy (rule-based or learned): one advisory per aircraft."""

    def act(self, observation: Observation) -> np.ndarray:
        """Advisory codes (:class:`Advisory`) for every aircraft, shape (batch, n_max) [int]."""
        ...


class HoldPolicy:
    """The ``none`` policy: always hold (no advisories, no alerts)."""

    def act(self, observation: Observation) -> np.ndarray:
        """HOLD everywhere, shape (batch, n_max)."""
        return np.full(observation.due.shape, Advisory.HOLD, dtype=np.int8)


def observe(
    t_s: float, state: TrafficState, routes: RouteTable, detector: IntruderDetector
) -> Observation:
    """Build the observation of every airborne aircraft of the batch."""
    due = state.airborne
    leg = routes.leg_index(state.route, state.s_m)
    velocity = routes.direction[state.route, leg] * state.speed_mps[..., None]
    intruders = detector.detect(due, state.route, state.s_m, state.xy_m, velocity)
    return Observation(
        t_s=t_s,
        due=due,
        route=state.route,
        distance_to_goal_m=routes.length_m[state.route] - state.s_m,
        speed_mps=state.speed_mps,
        target_mps=state.target_mps,
        cruise_mps=state.cruise_mps,
        heading_rad=routes.heading_rad(state.route, state.s_m),
        xy_m=state.xy_m,
        intruders=intruders,
    )


def observe_airborne(
    t_s: float, state: TrafficState, detector: IntruderDetector
) -> tuple[Observation, TrafficState, np.ndarray, np.ndarray]:
    """:func:`observe` on the airborne aircraft packed (:func:`~deconflict.sim.state.
    pack_airborne`), at least ``k_max + 1`` wide so that the intruder arrays keep the shape
    they have on every slot: the same values, at the cost of the airborne aircraft only.

    Returns:
        (observation, packed state, slot of every column, column is airborne).
    """
    width = state.shape[1] if detector.k_max is None else detector.k_max + 1
    packed, slot, valid = pack_airborne(state, width)
    return observe(t_s, packed, detector.routes, detector), packed, slot, valid


def advisory_targets(
    advisories: np.ndarray,
    due: np.ndarray,
    target_mps: np.ndarray,
    cruise_mps: np.ndarray,
    aircraft: AircraftPerformance,
    ceiling: str = "cruise",
) -> np.ndarray:
    """Commanded speeds for advisories; NaN (keep) for HOLD and for aircraft not due.

    Args:
        advisories: codes of :class:`Advisory`, (batch, n_max).
        due: aircraft the advisories apply to, (batch, n_max) [bool].
        target_mps: speeds commanded now, (batch, n_max) [m/s].
        cruise_mps: cruise speed per flight, (batch, n_max) [m/s].
        aircraft: envelope (min, max) and step Δv.
        ceiling: SPEED_UP goes no higher than the flight's ``cruise`` speed or the ``max``.

    Returns:
        New commanded speed, within [min, ceiling] (or the current command if that is
        already higher: speeding up never slows an aircraft down), (batch, n_max) [m/s].
    """
    dv, v_min = aircraft.speed_step_mps, aircraft.min_speed_mps
    top = cruise_mps if ceiling == "cruise" else np.full_like(target_mps, aircraft.max_speed_mps)
    up = np.maximum(np.minimum(target_mps + dv, top), target_mps)
    new = np.select(
        [
            advisories == Advisory.SLOW_DOWN,
            advisories == Advisory.SPEED_UP,
            advisories == Advisory.MINIMUM,
        ],
        [np.maximum(target_mps - dv, v_min), up, np.full_like(target_mps, v_min)],
        default=np.nan,
    )
    return np.where(due, np.clip(new, v_min, aircraft.max_speed_mps), np.nan)


class PolicyHook:
    """A :class:`~deconflict.sim.state.DecisionHook` that asks a policy for advisories."""

    def __init__(
        self,
        policy: TacticalPolicy,
        detector: IntruderDetector,
        aircraft: AircraftPerformance,
        ceiling: str = "cruise",
    ) -> None:
        """Wrap ``policy``.

        Args:
            policy: gives the advisories.
            detector: finds each aircraft's intruders (built for the simulated network).
            aircraft: speed envelope and Δv.
            ceiling: one of :data:`SPEED_CEILINGS` (see :func:`advisory_targets`).
        """
        if ceiling not in SPEED_CEILINGS:
            raise InputError(
                f"unknown speed ceiling '{ceiling}': use one of {', '.join(SPEED_CEILINGS)}"
            )
        self.policy, self.detector = policy, detector
        self.aircraft, self.ceiling = aircraft, ceiling

    def __call__(self, t_s: float, state: TrafficState) -> Controls | None:
        """Advisories for every airborne aircraft, as commanded speeds (NaN = keep).

        The policy sees the airborne aircraft packed (:func:`observe_airborne`): the
        advisories are the same as on every slot, at the cost of the airborne only.
        """
        if not state.airborne.any():
            return None
        obs, packed, slot, valid = observe_airborne(t_s, state, self.detector)
        advisories = np.asarray(self.policy.act(obs))
        if advisories.shape != obs.due.shape:
            raise ValueError(
                f"policy returned advisories of shape {advisories.shape}, expected {obs.due.shape}"
            )
        targets = advisory_targets(
            advisories, obs.due, packed.target_mps, packed.cruise_mps, self.aircraft, self.ceiling
        )
        # A policy that issues several commands per decision (the authors' rule) counts them
        # itself; otherwise the simulator counts one per target that differs from the speed.
        count = getattr(self.policy, "commands", None)
        commands = None if count is None else count(obs, self.aircraft)
        n_max = state.shape[1]
        if commands is not None:
            commands = unpack_airborne(np.asarray(commands, np.int64), slot, valid, n_max)
        targets = unpack_airborne(targets, slot, valid, n_max, np.nan)
        return Controls(target_speed_mps=targets, commands=commands)


@dataclass(frozen=True)
class PolicyHookFactory:
    """A :data:`~deconflict.sim.state.HookFactory` giving each batch one :class:`PolicyHook`.

    The policy and the detector are shared by all batches, so they must keep no
    per-episode state (the rule-based and the learned policies keep none).
    """

    policy: TacticalPolicy
    """Shared policy."""
    detector: IntruderDetector
    """Intruder detection for the simulated network."""
    aircraft: AircraftPerformance
    """Speed envelope and Δv."""
    ceiling: str = "cruise"
    """What SPEED_UP speeds up toward (see :data:`SPEED_CEILINGS`)."""

    def __call__(
        self, episodes: Sequence[Episode], seeds: Sequence[np.random.SeedSequence]
    ) -> list[DecisionHook]:
        """One hook for the batch (the policy needs no randomness)."""
        return [PolicyHook(self.policy, self.detector, self.aircraft, self.ceiling)]

"""Traffic state (struct of arrays), the episodes it starts from, and the controls through
which planners and policies act."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np

from deconflict.demand.schedule import Schedule
from deconflict.sim.kernel import AIRBORNE, ARRIVED, WAITING

__all__ = [
    "AIRBORNE",
    "ARRIVED",
    "WAITING",
    "Controls",
    "DecisionHook",
    "Episode",
    "HookFactory",
    "TrafficState",
    "pack_airborne",
    "unpack_airborne",
]


@dataclass(frozen=True)
class Episode:
    """One episode's input: a schedule with cruise speeds and the release time of each flight."""

    schedule: Schedule
    """Flights; ``cruise_speed_mps`` must be set."""
    release_s: np.ndarray
    """Release time per flight, same order, shape (n,) [s]."""


@dataclass
class TrafficState:
    """Every flight of a batch of episodes, one array per quantity, shape (batch, n_max).

    Slots with ``exists == False`` pad episodes with fewer flights and never fly.
    """

    exists: np.ndarray
    """Slot holds a real flight, (batch, n_max) [bool]."""
    route: np.ndarray
    """Route index, (batch, n_max) [int]."""
    cruise_mps: np.ndarray
    """Cruise speed of the flight, (batch, n_max) [m/s]."""
    scheduled_s: np.ndarray
    """Scheduled departure S_f, (batch, n_max) [s]."""
    release_s: np.ndarray
    """Release time R_f (may be changed by a hook until departure), (batch, n_max) [s]."""
    status: np.ndarray
    """WAITING / AIRBORNE / ARRIVED, (batch, n_max) [int8]. ARRIVED means "has left the
    simulation": at its destination, or removed by a collision (``collide_s`` set)."""
    s_m: np.ndarray
    """Arc length flown along the route, (batch, n_max) [m]."""
    speed_mps: np.ndarray
    """Current speed, (batch, n_max) [m/s]."""
    target_mps: np.ndarray
    """Commanded speed the aircraft accelerates toward, (batch, n_max) [m/s]."""
    xy_m: np.ndarray
    """Current position, (batch, n_max, 2) [m]."""
    depart_s: np.ndarray
    """Actual departure time (NaN before departure), (batch, n_max) [s]."""
    arrive_s: np.ndarray
    """Arrival time (NaN before arrival), (batch, n_max) [s]."""
    alerts: np.ndarray
    """Speed-change advisories received (changes of the commanded speed), (batch, n_max) [int]."""
    commands: np.ndarray
    """Speed commands issued whose target differs from the rounded current speed [kt], as the
    authors' code counts alerts (a policy may issue several in one decision), (batch, n_max)."""
    collide_s: np.ndarray
    """Time the flight left the simulation in a collision (NaN if it did not),
    (batch, n_max) [s]."""
    mark_s: np.ndarray
    """Time the flight's paper-basis hours end: it reaches the paper-hours margin past the last
    waypoint before its destination (NaN before), (batch, n_max) [s]."""

    @property
    def airborne(self) -> np.ndarray:
        """Airborne mask, (batch, n_max) [bool]."""
        return self.status == AIRBORNE

    @property
    def shape(self) -> tuple[int, int]:
        """(batch, n_max)."""
        return self.exists.shape  # type: ignore[return-value]


def pack_airborne(
    state: TrafficState, min_width: int = 1
) -> tuple[TrafficState, np.ndarray, np.ndarray]:
    """The airborne flights of every row packed to the front, in slot order.

    A decision hook that looks only at airborne aircraft can work on the packed state: with
    one slot per flight, a city day has some 2,400 slots and about 200 airborne at once, and
    per-slot work (detection, features, the network) costs by slots. The order of the
    airborne flights is kept, so slot-index tie breaks and the row-major order of sampled
    actions are unchanged.

    Args:
        state: the batch, (batch, n_max).
        min_width: pack to at least this many columns (never more than n_max), so that
            consumers whose array shapes follow the width see the shapes they would
            unpacked (e.g. the ``k_max`` intruders of a detector).

    Returns:
        (packed state of width w, slot of every packed column (batch, w), column holds an
        airborne flight (batch, w)). Padding columns hold other, distinct slots of the row,
        marked ARRIVED and not existing, so they are never airborne.
    """
    due = state.airborne
    count = due.sum(axis=1)
    width = min(state.shape[1], max(int(count.max(initial=0)), min_width))
    order = np.argsort(~due, axis=1, kind="stable")[:, :width]
    valid = np.arange(width) < count[:, None]
    rows = np.arange(len(order))[:, None]
    packed = TrafficState(**{f.name: getattr(state, f.name)[rows, order] for f in fields(state)})
    packed.status = np.where(valid, packed.status, ARRIVED).astype(np.int8)
    packed.exists = packed.exists & valid
    return packed, order, valid


def unpack_airborne(
    values: np.ndarray, slot: np.ndarray, valid: np.ndarray, n_max: int, fill: float = 0
) -> np.ndarray:
    """Per-column ``values`` of a :func:`pack_airborne` state back in their slots.

    Args:
        values: (batch, width, ...) for the packed columns.
        slot: the slot of every packed column, as :func:`pack_airborne` returned it.
        valid: the columns holding an airborne flight, as :func:`pack_airborne` returned them.
        n_max: slots per row of the unpacked state.
        fill: value of every slot without a valid column.

    Returns:
        (batch, n_max, ...), of the dtype of ``values``.
    """
    out = np.full((values.shape[0], n_max, *values.shape[2:]), fill, dtype=values.dtype)
    keep = valid.reshape(valid.shape + (1,) * (values.ndim - 2))
    out[np.arange(len(slot))[:, None], slot] = np.where(keep, values, out[:, :1])
    return out


@dataclass(frozen=True)
class Controls:
    """What a decision hook asks for at a decision instant; NaN entries mean "leave as is"."""

    target_speed_mps: np.ndarray | None = None
    """New commanded speed per flight, (batch, n_max) [m/s]; applied to airborne flights only,
    clipped to the aircraft envelope; every change counts as one alert."""
    release_s: np.ndarray | None = None
    """New release time per flight, (batch, n_max) [s]; applied to waiting flights only."""
    commands: np.ndarray | None = None
    """Speed commands issued per flight at this decision, (batch, n_max) [int], for policies
    that issue several (the authors' rule); None counts each given target that differs from
    the rounded current speed as one."""


class DecisionHook(Protocol):
    """Called by the simulator at every decision instant (every ``decision_interval_s``).

    Strategic (online releases) and tactical (speed advisories) components act
    only through this hook; with no hook, aircraft fly their cruise speed and
    depart at their planned release.
    """

    def __call__(self, t_s: float, state: TrafficState) -> Controls | None:
        """Look at ``state`` at time ``t_s`` [s] and return controls (or None for no change)."""
        ...


HookFactory = Callable[
    [Sequence[Episode], Sequence[np.random.SeedSequence]], Sequence[DecisionHook]
]
"""Builds the decision hooks for one batch of episodes, given the episodes and their seeds.

Hooks hold per-batch state (and any randomness, drawn from the episode seeds), so
a new set is made for every batch.
"""

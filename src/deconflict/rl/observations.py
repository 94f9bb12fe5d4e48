"""Normalised policy inputs from a tactical :class:`~deconflict.tactical.policy.Observation`.

Ownship (SPEC §5: distance to goal, speed, heading, d_NMAC; plus its cruise
speed) and, per detected intruder, distance to goal, speed, heading, distance to
the ownship (SPEC §5) plus the relative position and velocity in the ownship's
frame and both aircraft's remaining distance to their first shared conflict
point. Everything is scaled to about [-1, 1] (min-max or by the observation
range); absent intruders are masked. The feature names are stored in every
model file, and a model is refused for a different feature set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deconflict.airspace.network import AircraftPerformance
from deconflict.tactical.policy import Observation

OWN_FEATURES = (
    "distance_to_goal",
    "speed",
    "heading_sin",
    "heading_cos",
    "d_nmac",
    "cruise_speed",
)
"""Ownship feature names, in input order."""
INTRUDER_FEATURES = (
    "distance_to_goal",
    "speed",
    "rel_heading_sin",
    "rel_heading_cos",
    "distance",
    "rel_x",
    "rel_y",
    "rel_vx",
    "rel_vy",
    "own_to_conflict",
    "intruder_to_conflict",
)
"""Per-intruder feature names, in input order (relative quantities in the ownship frame)."""
FEATURE_SET = "deconflict-obs-v1"
"""Name of this feature set, checked when a model is loaded."""


@dataclass(frozen=True)
class Scales:
    """Normalisation constants of one network and aircraft type."""

    route_length_m: float
    """Longest route [m]: distances to goal are divided by it."""
    range_m: float
    """Observation range [m]: distances between aircraft are divided by it."""
    nmac_m: float
    """NMAC threshold [m]."""
    min_speed_mps: float
    """Speed scale lower end [m/s]."""
    max_speed_mps: float
    """Speed scale upper end [m/s]."""

    @classmethod
    def of(
        cls, route_length_m: float, range_m: float, nmac_m: float, aircraft: AircraftPerformance
    ) -> Scales:
        """Scales for a network's longest route and an aircraft envelope."""
        return cls(route_length_m, range_m, nmac_m, aircraft.min_speed_mps, aircraft.max_speed_mps)

    def speed(self, v: np.ndarray) -> np.ndarray:
        """Min-max scaled speed, 0 at the minimum and 1 at the maximum."""
        return (v - self.min_speed_mps) / (self.max_speed_mps - self.min_speed_mps)


@dataclass(frozen=True)
class Features:
    """Network inputs for every aircraft of a batch."""

    own: np.ndarray
    """(batch, n_max, len(OWN_FEATURES)) [float32]."""
    intruders: np.ndarray
    """(batch, n_max, k_max, len(INTRUDER_FEATURES)) [float32]; zeros where masked."""
    mask: np.ndarray
    """(batch, n_max, k_max) [bool]."""


def build_features(obs: Observation, scales: Scales) -> Features:
    """Features of every aircraft in ``obs`` (entries of aircraft not due are meaningless)."""
    heading = obs.heading_rad
    own = np.stack(
        [
            obs.distance_to_goal_m / scales.route_length_m,
            scales.speed(obs.speed_mps),
            np.sin(heading),
            np.cos(heading),
            np.full(heading.shape, scales.nmac_m / scales.range_m),
            scales.speed(obs.cruise_mps),
        ],
        axis=-1,
    )
    intr = obs.intruders
    mask = intr.mask
    idx = np.where(mask, intr.index, 0)

    rows = np.arange(idx.shape[0])[:, None, None]

    def gather(a: np.ndarray) -> np.ndarray:
        """(batch, n_max) -> each aircraft's intruders' values, (batch, n_max, k_max). Indexed
        directly: repeating ``a`` per aircraft first was (batch, n_max, n_max), quadratic in
        the flights of the day (a 2,400-flight city day spent most of its time there)."""
        return a[rows, idx]

    rel_heading = gather(heading) - heading[..., None]
    # Rotate relative vectors into the ownship frame: x along track, y to the left.
    ux, uy = np.sin(heading)[..., None], np.cos(heading)[..., None]  # track unit vector (E, N)

    def to_own(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return v[..., 0] * ux + v[..., 1] * uy, -v[..., 0] * uy + v[..., 1] * ux

    rx, ry = to_own(intr.rel_xy_m)
    vx, vy = to_own(intr.rel_velocity_mps)
    v_span = scales.max_speed_mps
    conflict_own = np.nan_to_num(intr.own_to_conflict_m, nan=2 * scales.range_m)
    conflict_int = np.nan_to_num(intr.intruder_to_conflict_m, nan=2 * scales.range_m)
    per = np.stack(
        [
            gather(obs.distance_to_goal_m) / scales.route_length_m,
            scales.speed(gather(obs.speed_mps)),
            np.sin(rel_heading),
            np.cos(rel_heading),
            np.where(mask, intr.distance_m, 0.0) / scales.range_m,
            rx / scales.range_m,
            ry / scales.range_m,
            vx / v_span,
            vy / v_span,
            np.minimum(conflict_own, 2 * scales.range_m) / scales.range_m,
            np.minimum(conflict_int, 2 * scales.range_m) / scales.range_m,
        ],
        axis=-1,
    )
    per = np.where(mask[..., None], per, 0.0)
    return Features(own.astype(np.float32), per.astype(np.float32), mask)

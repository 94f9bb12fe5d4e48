"""The policy's inputs at a decision instant in one compiled pass: detection, features and
nearest-neighbour distances of every airborne aircraft of a batch.

The decision hook runs at every decision instant of every batch (a ``marl-wide`` batch has
some 1,200 instants, most of them with a handful of aircraft airborne). Built from numpy
array operations (:func:`~deconflict.tactical.policy.observe`, then
:func:`~deconflict.rl.observations.build_features` and
:func:`~deconflict.rl.mdp.nearest_airborne_m`), an instant cost about 1.5 ms whatever its
traffic: a hundred array calls, each with its fixed overhead. Here one pass over the
airborne pairs of each row computes the same numbers, with the same floating-point
operations in the same order, so the inputs are equal bit for bit (tests compare them at
every instant of flown batches): training and evaluation replay exactly as before.

The transcendental functions stay in numpy (the track angles per leg once, the sines and
cosines of relative headings per instant), so that no libm of the compiler can differ from
numpy's: the compiled pass does only additions, multiplications, divisions and ``hypot``
(the C library's, as numpy's). It shares the detector's conflict-point search and "ahead"
test (inlined from :mod:`deconflict.tactical.detection`); numba's disk cache does not notice a
change to them, so clear the ``__pycache__`` folders after editing those helpers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from deconflict.rl.observations import (
    INTRUDER_FEATURES,
    OWN_FEATURES,
    Features,
    Scales,
    build_features,
)
from deconflict.sim.state import TrafficState, pack_airborne, unpack_airborne
from deconflict.tactical.detection import IntruderDetector, _is_ahead, _shared_point
from deconflict.tactical.policy import observe_airborne

_REL_SIN, _REL_COS = (
    INTRUDER_FEATURES.index("rel_heading_sin"),
    INTRUDER_FEATURES.index("rel_heading_cos"),
)


@dataclass(frozen=True)
class AgentInputs:
    """Policy inputs of the airborne aircraft of a batch, in row-major (row, slot) order."""

    airborne: np.ndarray
    """The aircraft described, (batch, n_max) [bool]; ``features`` row r is its r-th True."""
    features: Features
    """Own (a, own), intruders (a, k_max, intruder) and mask (a, k_max) of the a airborne
    aircraft."""
    nearest_m: np.ndarray
    """Distance to the nearest other airborne aircraft, (batch, n_max) [m]; +inf where there
    is none and for aircraft not airborne."""

    def unpacked(self) -> Features:
        """``features`` in their slots, (batch, n_max, ...), zeros (mask False) elsewhere."""
        air = self.airborne
        f = self.features
        own = np.zeros((*air.shape, f.own.shape[-1]), np.float32)
        intr = np.zeros((*air.shape, *f.intruders.shape[1:]), np.float32)
        mask = np.zeros((*air.shape, f.mask.shape[-1]), bool)
        own[air], intr[air], mask[air] = f.own, f.intruders, f.mask
        return Features(own, intr, mask)


class InputBuilder:
    """Builds :class:`AgentInputs` for one network, detection mode and set of scales."""

    def __init__(self, detector: IntruderDetector, scales: Scales) -> None:
        """Precompute the track angle, its sine and cosine of every leg (numpy's functions,
        as :meth:`~deconflict.sim.routes.RouteTable.heading_rad` and the features use)."""
        self.detector, self.scales = detector, scales
        routes = detector.routes
        d = routes.direction
        self.heading = np.arctan2(d[..., 0], d[..., 1])
        self.sin_heading, self.cos_heading = np.sin(self.heading), np.cos(self.heading)
        self._args = (
            routes.cumulative_m,
            routes.n_legs.astype(np.int64),
            routes.direction,
            routes.length_m,
            self.heading,
            self.sin_heading,
            self.cos_heading,
            detector.points.own_m,
            detector.points.other_m,
            detector.range_m,
            detector.mode == "forward",
            scales.route_length_m,
            scales.range_m,
            scales.nmac_m,
            scales.min_speed_mps,
            scales.max_speed_mps,
        )

    def kept(self, n_max: int) -> int:
        """Intruders kept per aircraft in a row of ``n_max`` slots (what the detector keeps on
        the same row, packed or not)."""
        others = max(n_max - 1, 1)
        return min(self.detector.k_max or others, others)

    def __call__(self, state: TrafficState) -> AgentInputs:
        """The inputs of every airborne aircraft of ``state``."""
        air = state.airborne
        count = int(air.sum())
        k = self.kept(state.shape[1])
        own = np.zeros((count, len(OWN_FEATURES)), np.float32)
        intr = np.zeros((count, k, len(INTRUDER_FEATURES)), np.float32)
        mask = np.zeros((count, k), bool)
        rel_heading = np.zeros((count, k))
        nearest = np.full(state.shape, np.inf)
        _inputs_kernel(
            np.ascontiguousarray(air),
            np.ascontiguousarray(state.route, np.int64),
            np.ascontiguousarray(state.s_m, np.float64),
            np.ascontiguousarray(state.xy_m, np.float64),
            np.ascontiguousarray(state.speed_mps, np.float64),
            np.ascontiguousarray(state.cruise_mps, np.float64),
            *self._args,
            own,
            intr,
            mask,
            rel_heading,
            nearest,
        )
        present = rel_heading[mask]  # numpy's sine and cosine, as build_features takes them
        intr[..., _REL_SIN][mask] = np.sin(present)
        intr[..., _REL_COS][mask] = np.cos(present)
        return AgentInputs(air, Features(own, intr, mask), nearest)


def nearest_airborne_m(state: TrafficState) -> np.ndarray:
    """Distance from every airborne aircraft to the nearest other airborne one, (batch, n);
    +inf if there is none, and for aircraft not airborne.

    The safety reward counts every neighbour, not only the observed (detected) ones: an
    aircraft that slows down into the path of the one behind shares the penalty, so a
    shared policy cannot buy its own safety by pushing conflicts onto its followers.
    This is the definition in array operations, over the airborne aircraft packed; a
    decision takes the same numbers from :class:`InputBuilder`'s compiled pass.
    """
    packed_state, slot, valid = pack_airborne(state)
    xy = packed_state.xy_m
    rel = xy[:, :, None, :] - xy[:, None, :, :]
    dist = np.hypot(rel[..., 0], rel[..., 1])
    both = valid[:, :, None] & valid[:, None, :]
    np.einsum("bii->bi", both)[...] = False
    nearest = np.where(both, dist, np.inf).min(axis=-1)
    return unpack_airborne(nearest, slot, valid, state.shape[1], np.inf)


class NumpyInputs:
    """:class:`AgentInputs` from the definitions in array operations: the tactical observation
    of the airborne aircraft (:func:`~deconflict.tactical.policy.observe_airborne`),
    :func:`~deconflict.rl.observations.build_features` and :func:`nearest_airborne_m`. What
    the decision hook computed before :class:`InputBuilder`, which tests and
    ``benchmarks/decision_inputs.py`` hold to it."""

    def __init__(self, detector: IntruderDetector, scales: Scales) -> None:
        self.detector, self.scales = detector, scales

    def __call__(self, state: TrafficState) -> AgentInputs:
        """The inputs of every airborne aircraft of ``state``."""
        obs, _, _, valid = observe_airborne(0.0, state, self.detector)
        f = build_features(obs, self.scales)  # packed columns keep slot order: row-major
        features = Features(f.own[valid], f.intruders[valid], f.mask[valid])
        return AgentInputs(state.airborne, features, nearest_airborne_m(state))


@numba.njit(cache=True, nogil=True)
def _leg(cumulative: np.ndarray, n_legs: np.ndarray, r: int, s: float) -> int:
    """:meth:`~deconflict.sim.routes.RouteTable.leg_index` of one aircraft."""
    leg = 0
    for p in range(1, cumulative.shape[1] - 1):
        if cumulative[r, p] <= s:
            leg += 1
    return min(leg, n_legs[r] - 1) if cumulative.shape[1] > 2 else 0


@numba.njit(cache=True, nogil=True)
def _inputs_kernel(
    airborne: np.ndarray,
    route: np.ndarray,
    s: np.ndarray,
    xy: np.ndarray,
    speed: np.ndarray,
    cruise: np.ndarray,
    cumulative: np.ndarray,
    n_legs: np.ndarray,
    direction: np.ndarray,
    length: np.ndarray,
    heading: np.ndarray,
    sin_heading: np.ndarray,
    cos_heading: np.ndarray,
    own_pts: np.ndarray,
    other_pts: np.ndarray,
    detect_range: float,
    forward: bool,
    route_scale: float,
    range_scale: float,
    nmac_m: float,
    v_min: float,
    v_max: float,
    own: np.ndarray,
    intr: np.ndarray,
    mask: np.ndarray,
    rel_heading: np.ndarray,
    nearest: np.ndarray,
) -> None:
    """Fill the outputs (``own`` … ``rel_heading`` zeroed, ``nearest`` +inf) of every airborne
    aircraft, row-major. Detection is :func:`~deconflict.tactical.detection._detect_kernel`'s
    (nearest ``k`` first, ties by lower slot), over the airborne slots in slot order; every
    feature is :func:`~deconflict.rl.observations.build_features`' expression, evaluated in
    float64 and rounded to float32 on storing."""
    batch, n = airborne.shape
    k_max = intr.shape[1]
    span = v_max - v_min
    conflict_cap = 2 * range_scale
    slots = np.empty(n, np.int64)
    legs = np.empty(n, np.int64)
    index = np.empty(k_max, np.int64)
    dist = np.empty(k_max)
    own_c = np.empty(k_max)
    other_c = np.empty(k_max)
    row = 0
    for b in range(batch):
        m = 0
        for i in range(n):
            if airborne[b, i]:
                slots[m] = i
                legs[m] = _leg(cumulative, n_legs, route[b, i], s[b, i])
                m += 1
        for ii in range(m):
            i = slots[ii]
            ri, si = route[b, i], s[b, i]
            xi, yi = xy[b, i, 0], xy[b, i, 1]
            count = 0
            for q in range(k_max):
                dist[q] = np.inf
            for jj in range(m):
                if jj == ii:
                    continue
                j = slots[jj]
                d = np.hypot(xy[b, j, 0] - xi, xy[b, j, 1] - yi)
                if d < nearest[b, i]:
                    nearest[b, i] = d
                if d > detect_range or (count == k_max and d >= dist[k_max - 1]):
                    continue
                own_d, other_d = _shared_point(own_pts, other_pts, ri, route[b, j], si, s[b, j])
                if forward and not _is_ahead(own_d, other_d, j, i):
                    continue  # not ahead (NaN: no shared point)
                pos = min(count, k_max - 1)  # insert into the sorted list, dropping the farthest
                while pos > 0 and dist[pos - 1] > d:
                    index[pos], dist[pos] = index[pos - 1], dist[pos - 1]
                    own_c[pos], other_c[pos] = own_c[pos - 1], other_c[pos - 1]
                    pos -= 1
                index[pos], dist[pos], own_c[pos], other_c[pos] = jj, d, own_d, other_d
                count = min(count + 1, k_max)
            # ownship features
            li = legs[ii]
            ux, uy = sin_heading[ri, li], cos_heading[ri, li]
            vix, viy = direction[ri, li, 0] * speed[b, i], direction[ri, li, 1] * speed[b, i]
            own[row, 0] = (length[ri] - si) / route_scale
            own[row, 1] = (speed[b, i] - v_min) / span
            own[row, 2] = ux
            own[row, 3] = uy
            own[row, 4] = nmac_m / range_scale
            own[row, 5] = (cruise[b, i] - v_min) / span
            for q in range(count):
                jj = index[q]
                j, lj, rj = slots[jj], legs[jj], route[b, slots[jj]]
                rx, ry = xy[b, j, 0] - xi, xy[b, j, 1] - yi
                vx = direction[rj, lj, 0] * speed[b, j] - vix
                vy = direction[rj, lj, 1] * speed[b, j] - viy
                a = own_c[q] if not np.isnan(own_c[q]) else conflict_cap
                c = other_c[q] if not np.isnan(other_c[q]) else conflict_cap
                mask[row, q] = True
                rel_heading[row, q] = heading[rj, lj] - heading[ri, li]
                intr[row, q, 0] = (length[rj] - s[b, j]) / route_scale
                intr[row, q, 1] = (speed[b, j] - v_min) / span
                intr[row, q, 4] = dist[q] / range_scale
                intr[row, q, 5] = (rx * ux + ry * uy) / range_scale
                intr[row, q, 6] = (-rx * uy + ry * ux) / range_scale
                intr[row, q, 7] = (vx * ux + vy * uy) / v_max
                intr[row, q, 8] = (-vx * uy + vy * ux) / v_max
                intr[row, q, 9] = min(a, conflict_cap) / range_scale
                intr[row, q, 10] = min(c, conflict_cap) / range_scale
            row += 1

"""Intruder detection: which aircraft each ownship watches, nearest first (SPEC §5).

Two modes, shared by the rule-based and the learned policies:

``all``
    every other airborne aircraft within the observation range.
``forward``
    only the aircraft *ahead* of the ownship (the paper's Stackelberg
    leader/follower relation), within the observation range.

**Definition of "ahead".** The network geometry gives, for every ordered pair
of routes, their *conflict points*: every place where the two polylines meet
(a shared waypoint, a crossing of two legs, or the ends of a shared stretch),
as a pair of arc lengths, one along each route. A route meets itself at its
own vertices, so two aircraft on the same route share every vertex ahead of
both. For ownship *i* at arc length s_i and aircraft *j* at s_j:

1. the pair's *shared* conflict points are those neither aircraft has passed
   (remaining distance ≥ 0 along each aircraft's own route);
2. with none (the paths never meet again, e.g. they diverged after a shared
   point), *i* and *j* do not see each other;
3. otherwise the *first* shared point is the one with the smallest sum of the
   two remaining distances (a symmetric choice, so both aircraft agree on it);
4. *j* is ahead of *i* when *j*'s remaining distance to that point is smaller
   than *i*'s; an exact tie (within 1 µm) goes to the lower slot index.

Distance rather than time decides, so that the relation cannot flip when an
aircraft changes speed and so that, in trail on a shared leg, the physical
leader is always the leader. The relation is strict: of two aircraft that
share a point exactly one is ahead, so no pair ever watches each other. Merge
(U and D before N_1: the one nearer N_1 leads, and keeps leading after N_1 on
the shared legs), crossing (U and C before N_2: the one nearer N_2 leads) and
in-trail cases all follow from the same rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from deconflict.airspace.network import Network
from deconflict.errors import InputError
from deconflict.sim.routes import RouteTable
from deconflict.tactical.options import DETECTION_MODES

_TIE_M = 1e-6
"""Remaining distances closer than this count as a tie, broken by slot index [m]."""
_MEET_TOL_M = 1e-3
"""Route legs closer than this meet (shared waypoints coincide to float precision) [m]."""


@dataclass(frozen=True)
class ConflictPoints:
    """Where every ordered pair of routes meets, as arc lengths along each route."""

    own_m: np.ndarray
    """Arc length along the first route, (n_routes, n_routes, p_max) [m]; NaN pads."""
    other_m: np.ndarray
    """Arc length along the second route of the same points, (n_routes, n_routes, p_max) [m]."""

    @classmethod
    def from_network(cls, network: Network) -> ConflictPoints:
        """Intersect every pair of legs of every pair of routes (once per network)."""
        routes = network.routes
        found = [
            [_route_meets(a.xy_m, a.cumulative_m, b.xy_m, b.cumulative_m) for b in routes]
            for a in routes
        ]
        p_max = max(1, max(len(p) for row in found for p in row))
        n = len(routes)
        own = np.full((n, n, p_max), np.nan)
        other = np.full((n, n, p_max), np.nan)
        for i, row in enumerate(found):
            for j, points in enumerate(row):
                for k, (s_a, s_b) in enumerate(points):
                    own[i, j, k], other[i, j, k] = s_a, s_b
        return cls(own, other)


def _route_meets(
    xy_a: np.ndarray, cum_a: np.ndarray, xy_b: np.ndarray, cum_b: np.ndarray
) -> list[tuple[float, float]]:
    """Meeting points of two polylines as (arc length on a, arc length on b) [m], sorted."""
    points: list[tuple[float, float]] = []
    for i in range(len(xy_a) - 1):
        for j in range(len(xy_b) - 1):
            for t, u in _segment_meets(xy_a[i], xy_a[i + 1], xy_b[j], xy_b[j + 1]):
                s_a = cum_a[i] + t * (cum_a[i + 1] - cum_a[i])
                s_b = cum_b[j] + u * (cum_b[j + 1] - cum_b[j])
                if not any(abs(s_a - p) < 1.0 and abs(s_b - q) < 1.0 for p, q in points):
                    points.append((float(s_a), float(s_b)))
    return sorted(points)


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    """z component of the 2-D cross product a × b."""
    return float(a[0] * b[1] - a[1] * b[0])


def _segment_meets(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> list[tuple[float, float]]:
    """Fractions (t, u) along segments p0→p1 and q0→q1 where they meet.

    One point for a crossing or a touch, the two ends of the overlap for
    collinear overlapping segments, none otherwise.
    """
    r, s, w = p1 - p0, q1 - q0, q0 - p0
    len_r, len_s = float(np.hypot(*r)), float(np.hypot(*s))
    denom = _cross(r, s)
    if abs(denom) > 1e-12 * len_r * len_s:
        t, u = _cross(w, s) / denom, _cross(w, r) / denom
        tol_t, tol_u = _MEET_TOL_M / len_r, _MEET_TOL_M / len_s
        if -tol_t <= t <= 1 + tol_t and -tol_u <= u <= 1 + tol_u:
            return [(min(max(t, 0.0), 1.0), min(max(u, 0.0), 1.0))]
        return []
    if abs(_cross(w, r)) / len_r > _MEET_TOL_M:
        return []  # parallel, not collinear
    t0, t1 = sorted((float(w @ r) / len_r**2, float((q1 - p0) @ r) / len_r**2))
    lo, hi = max(t0, 0.0), min(t1, 1.0)
    if hi < lo - _MEET_TOL_M / len_r:
        return []
    ends = [lo] if hi - lo <= _MEET_TOL_M / len_r else [lo, hi]
    return [(t, float((p0 + t * r - q0) @ s) / len_s**2) for t in ends]


@dataclass(frozen=True)
class Intruders:
    """The intruders each ownship observes, nearest first, shape (batch, n_max, k_max).

    Padding entries (``mask == False``) hold index -1, distance +inf and zeros
    (NaN for the conflict-point distances); consumers must use the mask.
    """

    index: np.ndarray
    """Slot index of the intruder in the batch row, (batch, n_max, k_max) [int]."""
    mask: np.ndarray
    """Entry is a real intruder, (batch, n_max, k_max) [bool]."""
    distance_m: np.ndarray
    """Distance ownship–intruder, (batch, n_max, k_max) [m]."""
    rel_xy_m: np.ndarray
    """Intruder position minus ownship position, (batch, n_max, k_max, 2) [m]."""
    rel_velocity_mps: np.ndarray
    """Intruder velocity minus ownship velocity, (batch, n_max, k_max, 2) [m/s]."""
    own_to_conflict_m: np.ndarray
    """Ownship's remaining distance to the pair's first shared conflict point (NaN if none),
    (batch, n_max, k_max) [m]."""
    intruder_to_conflict_m: np.ndarray
    """Intruder's remaining distance to the same point (NaN if none), (batch, n_max, k_max) [m]."""

    @property
    def nearest_m(self) -> np.ndarray:
        """Distance to the nearest intruder, +inf when there is none, (batch, n_max) [m]."""
        if self.distance_m.shape[-1] == 0:
            return np.full(self.distance_m.shape[:-1], np.inf)
        return self.distance_m[..., 0]

    @property
    def count(self) -> np.ndarray:
        """Number of intruders observed, (batch, n_max) [int]."""
        return self.mask.sum(axis=-1)


@numba.njit(cache=True, nogil=True, inline="always")
def _shared_point(
    own_pts: np.ndarray, other_pts: np.ndarray, ri: int, rj: int, si: float, sj: float
) -> tuple[float, float]:
    """Remaining distances of aircraft i (route ``ri``, at ``si``) and j to their first shared
    conflict point (the smallest sum of the two), NaN, NaN if they share none."""
    best, own_d, other_d = np.inf, np.nan, np.nan
    for p in range(own_pts.shape[2]):  # NaN pads compare False
        a = own_pts[ri, rj, p] - si
        c = other_pts[ri, rj, p] - sj
        if a >= 0.0 and c >= 0.0 and a + c < best:
            best, own_d, other_d = a + c, a, c
    return own_d, other_d


@numba.njit(cache=True, nogil=True, inline="always")
def _is_ahead(own_d: float, other_d: float, j: int, i: int) -> bool:
    """Slot j is ahead of slot i, given :func:`_shared_point`'s distances (False for NaN)."""
    return own_d - other_d > _TIE_M or (abs(own_d - other_d) <= _TIE_M and j < i)


@numba.njit(cache=True, nogil=True)
def _detect_kernel(
    active: np.ndarray,
    route: np.ndarray,
    s: np.ndarray,
    xy: np.ndarray,
    own_pts: np.ndarray,
    other_pts: np.ndarray,
    range_m: float,
    forward: bool,
    out_index: np.ndarray,
    out_dist: np.ndarray,
    out_own: np.ndarray,
    out_other: np.ndarray,
) -> None:
    """Fill the (batch, n, k) outputs (prefilled with -1 / inf / NaN) with each ownship's
    nearest k intruders, ties by lower slot; see the module docstring for "ahead".

    One pass over the pairs of every episode, skipping inactive slots, instead of
    (batch, n, n) temporaries: the decision hook runs this for every batch every 5 s.
    """
    batch, n = active.shape
    k_max = out_index.shape[2]
    for b in range(batch):
        for i in range(n):
            if not active[b, i]:
                continue
            count = 0
            for j in range(n):
                if j == i or not active[b, j]:
                    continue
                d = np.hypot(xy[b, j, 0] - xy[b, i, 0], xy[b, j, 1] - xy[b, i, 1])
                if d > range_m or (count == k_max and d >= out_dist[b, i, k_max - 1]):
                    continue
                own_d, other_d = _shared_point(
                    own_pts, other_pts, route[b, i], route[b, j], s[b, i], s[b, j]
                )
                if forward and not _is_ahead(own_d, other_d, j, i):
                    continue  # not ahead (NaN: no shared point)
                pos = min(count, k_max - 1)  # insert into the sorted list, dropping the farthest
                while pos > 0 and out_dist[b, i, pos - 1] > d:
                    out_index[b, i, pos] = out_index[b, i, pos - 1]
                    out_dist[b, i, pos] = out_dist[b, i, pos - 1]
                    out_own[b, i, pos] = out_own[b, i, pos - 1]
                    out_other[b, i, pos] = out_other[b, i, pos - 1]
                    pos -= 1
                out_index[b, i, pos], out_dist[b, i, pos] = j, d
                out_own[b, i, pos], out_other[b, i, pos] = own_d, other_d
                count = min(count + 1, k_max)


class IntruderDetector:
    """Intruder detection over a whole batch (a compiled pass over pairs), one network and mode."""

    def __init__(
        self,
        network: Network,
        mode: str = "forward",
        range_m: float = 1500.0,
        k_max: int | None = None,
    ) -> None:
        """Precompute the network's conflict points.

        Args:
            network: route network the aircraft fly.
            mode: one of :data:`DETECTION_MODES`.
            range_m: observation range [m]; aircraft farther away are never observed.
            k_max: intruders kept per ownship (nearest first); None = all (n_max - 1).
        """
        if mode not in DETECTION_MODES:
            raise InputError(
                f"unknown detection mode '{mode}': use one of {', '.join(DETECTION_MODES)}"
            )
        if not range_m > 0:
            raise InputError(f"observation range must be > 0 m (got {range_m})")
        if k_max is not None and k_max < 1:
            raise InputError(f"k_max must be >= 1 (got {k_max})")
        self.mode, self.range_m, self.k_max = mode, float(range_m), k_max
        self.routes = RouteTable.from_network(network)
        self.points = ConflictPoints.from_network(network)

    def detect(
        self,
        active: np.ndarray,
        route: np.ndarray,
        s_m: np.ndarray,
        xy_m: np.ndarray,
        velocity_mps: np.ndarray | None = None,
    ) -> Intruders:
        """Intruders of every active aircraft, nearest first.

        Args:
            active: aircraft that can observe and be observed (airborne), (batch, n_max) [bool].
            route: route index, (batch, n_max).
            s_m: arc length flown, (batch, n_max) [m].
            xy_m: positions, (batch, n_max, 2) [m].
            velocity_mps: velocities, (batch, n_max, 2) [m/s]; None = zeros.
        """
        batch, n = active.shape
        k = min(self.k_max or max(n - 1, 1), max(n - 1, 1))
        index = np.full((batch, n, k), -1, dtype=np.int64)
        dist = np.full((batch, n, k), np.inf)
        own, other = np.full((batch, n, k), np.nan), np.full((batch, n, k), np.nan)
        _detect_kernel(
            np.ascontiguousarray(active, dtype=np.bool_),
            np.ascontiguousarray(route, np.int64),
            np.ascontiguousarray(s_m, np.float64),
            np.ascontiguousarray(xy_m, np.float64),
            self.points.own_m,
            self.points.other_m,
            self.range_m,
            self.mode == "forward",
            index,
            dist,
            own,
            other,
        )
        mask = index >= 0
        slot = (np.arange(batch)[:, None, None], np.where(mask, index, 0))
        vel = np.zeros_like(xy_m) if velocity_mps is None else velocity_mps
        m = mask[..., None]
        return Intruders(
            index=index,
            mask=mask,
            distance_m=dist,
            rel_xy_m=np.where(m, xy_m[slot] - xy_m[:, :, None, :], 0.0),
            rel_velocity_mps=np.where(m, vel[slot] - vel[:, :, None, :], 0.0),
            own_to_conflict_m=own,
            intruder_to_conflict_m=other,
        )

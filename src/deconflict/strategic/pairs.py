"""Nominal trajectories of flight pairs: the release offsets that bring them too close, exactly.

A flight's nominal trajectory starts at its origin at release R and flies its route at its
cruise speed v until it reaches its destination, where it leaves (SPEC §1). For two flights i
and j, on legs a of route(i) and b of route(j), write x ∈ [0, A] and y ∈ [0, B] for the times
each has spent on its leg. Their separation is

    d(x, y) = c + p x − q y,      p = v_i e_a,  q = v_j e_b,  c = start_a − start_b,

and both are on those legs at the same instant exactly when the release offset is
δ = R_j − R_i = (x + α) − (y + β), α and β being the times at which each reaches its leg.
The pair is closer than D for offset δ iff some (x, y) of the rectangle [0, A] × [0, B] with
|d(x, y)| < D has x − y = δ − α + β. The set {|d| ≤ D} is an ellipse (a strip when the legs
are parallel), so its intersection with the rectangle is convex and the forbidden offsets of
one leg pair form one interval: the range of x − y over that convex set. Its end points lie
on an edge of the rectangle (where |d| ≤ D is a quadratic in one unknown) or at the
ellipse's own extreme in the direction x − y. This is the free-space diagram of Fréchet
distance computations, cut along the diagonal; no sampling is involved.

A pair's forbidden offsets are the union over its leg pairs. Merges, crossings and same-route
overtakes of different cruise speeds are all the same case here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from deconflict.airspace.network import Network
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError
from deconflict.sim.routes import RouteTable

_EPS = 1e-12


class Buffer(Protocol):
    """A time buffer per leg pair from the planned times at which each flight leaves its leg
    (:class:`~deconflict.strategic.eta_model.PairBuffers` is one)."""

    @property
    def max_s(self) -> float:
        """The largest buffer it gives [s]."""
        ...

    def __call__(self, tau_i_s: np.ndarray, tau_j_s: np.ndarray) -> np.ndarray:
        """Buffer [s] per element of the broadcast of the two arrays of times [s]."""
        ...


@dataclass(frozen=True)
class Trajectories:
    """The nominal (release, cruise speed, route) trajectories of one schedule's flights."""

    routes: RouteTable
    """Route geometry of the network."""
    route: np.ndarray
    """Route index per flight, shape (n,) [int]."""
    speed_mps: np.ndarray
    """Cruise speed per flight, shape (n,) [m/s]."""
    scheduled_s: np.ndarray
    """Scheduled departure S_f, shape (n,) [s]."""
    flight_id: np.ndarray | None = None
    """Flight id per flight, shape (n,), for messages (None: flights named by index)."""

    @classmethod
    def of(cls, schedule: Schedule, network: Network) -> Trajectories:
        """The trajectories of ``schedule`` on ``network`` (every cruise speed must be known)."""
        if schedule.cruise_speed_mps is None:
            raise InputError(
                "a conflict-free plan needs every flight's cruise speed: add a cruise_speed_kt "
                "column to the demand file, or draw speeds with a seed"
            )
        return cls(
            RouteTable.from_network(network),
            np.asarray(schedule.route, dtype=np.int64),
            np.asarray(schedule.cruise_speed_mps, dtype=float),
            np.asarray(schedule.scheduled_departure_s, dtype=float),
            np.asarray(schedule.flight_id),
        )

    def __len__(self) -> int:
        return len(self.route)

    def name(self, flight: int) -> str:
        """What messages call flight number ``flight``: its id (its index if ids are unknown)."""
        return str(flight if self.flight_id is None else self.flight_id[flight])

    @property
    def duration_s(self) -> np.ndarray:
        """Time from release to arrival per flight, shape (n,) [s]."""
        return self.routes.length_m[self.route] / self.speed_mps

    def legs(self, flights: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per flight and leg: start point (…, L, 2), velocity (…, L, 2) [m/s], time on the leg
        (…, L) [s], time at which the leg starts (…, L) [s] and whether the leg exists (…, L)."""
        rt = self.routes
        r = self.route[flights]
        v = self.speed_mps[flights][..., None]
        n_legs = rt.direction.shape[1]
        start = rt.vertices_m[r, :-1]
        cum = rt.cumulative_m[r]
        exists = np.arange(n_legs) < rt.n_legs[r][..., None]
        length = np.where(exists, np.diff(np.where(np.isfinite(cum), cum, 0.0), axis=-1), 0.0)
        t0 = np.where(exists, np.where(np.isfinite(cum[..., :-1]), cum[..., :-1], 0.0), 0.0) / v
        return start, rt.direction[r] * v[..., None], length / v, t0, exists


def _quadratic_range(
    w: np.ndarray, u: np.ndarray, d2: float, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The s ∈ [lo, hi] with |w + u s|² ≤ d2, as (first, last); NaN where there is none."""
    a = np.einsum("...k,...k->...", u, u)
    b = np.einsum("...k,...k->...", u, w)
    c = np.einsum("...k,...k->...", w, w) - d2
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        s0 = np.maximum((-b - root) / a, lo)
        s1 = np.minimum((-b + root) / a, hi)
    ok = (disc >= 0.0) & (a > _EPS) & (s0 <= s1)
    return np.where(ok, s0, np.nan), np.where(ok, s1, np.nan)


def leg_pair_offsets(
    traj: Trajectories,
    i: np.ndarray,
    j: np.ndarray,
    distance_m: float,
    buffer: Buffer | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Forbidden release offsets R_j − R_i of flight pairs (i, j), per leg pair.

    Returns (lo, hi), each of shape (m, L, L) [s]: the pair comes closer than ``distance_m``
    exactly for offsets in the open interval (lo, hi) of some leg pair; NaN = never on that
    leg pair. The union over the last two axes is the pair's forbidden set. With ``buffer``,
    each interval is widened on both sides by ``buffer(τ_i, τ_j)``, τ being the planned time
    since release at which each flight leaves its leg (a robust plan, :mod:`.eta_model`).
    """
    i, j = np.asarray(i, dtype=np.int64), np.asarray(j, dtype=np.int64)
    pa, va, ta, a0, ea = traj.legs(i)
    pb, vb, tb, b0, eb = traj.legs(j)
    # broadcast to (m, La, Lb, ...): leg a of i along axis 1, leg b of j along axis 2
    c = pa[:, :, None, :] - pb[:, None, :, :]
    p = np.broadcast_to(va[:, :, None, :], c.shape)
    q = np.broadcast_to(vb[:, None, :, :], c.shape)
    big_a = np.broadcast_to(ta[:, :, None], c.shape[:-1])
    big_b = np.broadcast_to(tb[:, None, :], c.shape[:-1])
    zero = np.zeros(c.shape[:-1])
    d2 = float(distance_m) ** 2
    cands = []
    for x0 in (zero, big_a):  # edges x = 0 and x = A: y ranges over an interval
        y0, y1 = _quadratic_range(c + p * x0[..., None], -q, d2, zero, big_b)
        cands += [x0 - y1, x0 - y0]
    for y0_ in (zero, big_b):  # edges y = 0 and y = B
        x0, x1 = _quadratic_range(c - q * y0_[..., None], p, d2, zero, big_a)
        cands += [x0 - y0_, x1 - y0_]
    # the ellipse's extremes of x − y, where they fall inside the rectangle
    m11, m21, m12, m22 = p[..., 0], p[..., 1], -q[..., 0], -q[..., 1]
    det = m11 * m22 - m12 * m21
    regular = np.abs(det) > _EPS * np.maximum(
        np.einsum("...k,...k->...", p, p), np.einsum("...k,...k->...", q, q)
    )
    safe = np.where(regular, det, 1.0)
    inv = np.stack([m22, -m12, -m21, m11], axis=-1) / safe[..., None]  # row-major M⁻¹
    k = np.stack([inv[..., 0] - inv[..., 2], inv[..., 1] - inv[..., 3]], axis=-1)  # M⁻ᵀ h
    k_norm = np.sqrt(np.einsum("...k,...k->...", k, k))
    for sign in (1.0, -1.0):
        w = sign * float(distance_m) * k / np.where(k_norm > 0, k_norm, 1.0)[..., None] - c
        x = inv[..., 0] * w[..., 0] + inv[..., 1] * w[..., 1]
        y = inv[..., 2] * w[..., 0] + inv[..., 3] * w[..., 1]
        inside = regular & (x >= 0) & (x <= big_a) & (y >= 0) & (y <= big_b)
        cands.append(np.where(inside, x - y, np.nan))
    stack = np.stack(cands, axis=-1)
    present = ~np.all(np.isnan(stack), axis=-1) & ea[:, :, None] & eb[:, None, :]
    shift = a0[:, :, None] - b0[:, None, :]
    with np.errstate(all="ignore"):
        lo = np.nanmin(np.where(present[..., None], stack, 0.0), axis=-1) + shift
        hi = np.nanmax(np.where(present[..., None], stack, 0.0), axis=-1) + shift
    if buffer is not None:
        pad = buffer((a0 + ta)[:, :, None], (b0 + tb)[:, None, :])
        lo, hi = lo - pad, hi + pad
    return np.where(present, lo, np.nan), np.where(present, hi, np.nan)


def min_distances(
    traj: Trajectories, release_s: np.ndarray, i: np.ndarray, j: np.ndarray
) -> np.ndarray:
    """Least distance [m] between flights i and j flown nominally from ``release_s``, per pair.

    An independent check of :func:`leg_pair_offsets`: for every leg pair, the closest approach
    of two points in linear motion over the time both are on those legs; inf when the two are
    never airborne at the same time.
    """
    i, j = np.asarray(i, dtype=np.int64), np.asarray(j, dtype=np.int64)
    pa, va, ta, a0, ea = traj.legs(i)
    pb, vb, tb, b0, eb = traj.legs(j)
    ri, rj = release_s[i][:, None, None], release_s[j][:, None, None]
    start_a, start_b = ri + a0[:, :, None], rj + b0[:, None, :]
    t0 = np.maximum(start_a, start_b)
    t1 = np.minimum(start_a + ta[:, :, None], start_b + tb[:, None, :])
    overlap = (t1 >= t0) & ea[:, :, None] & eb[:, None, :]
    pos_a = pa[:, :, None, :] + va[:, :, None, :] * (t0 - start_a)[..., None]
    pos_b = pb[:, None, :, :] + vb[:, None, :, :] * (t0 - start_b)[..., None]
    r0 = pos_a - pos_b
    rv = va[:, :, None, :] - vb[:, None, :, :]
    vv = np.einsum("...k,...k->...", rv, rv)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(vv > 0, -np.einsum("...k,...k->...", r0, rv) / vv, 0.0)
    u = np.clip(u, 0.0, np.maximum(t1 - t0, 0.0))
    closest = r0 + rv * u[..., None]
    dist = np.sqrt(np.einsum("...k,...k->...", closest, closest))
    return np.where(overlap, dist, np.inf).min(axis=(1, 2))


MAX_CHECKED_PAIRS = 64_000_000
"""Most flight pairs airborne together that one plan check lists (two int64 arrays: 1 GiB)."""


def overlapping_pairs(traj: Trajectories, release_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (i, j), i < j in release order, that is airborne at a common instant.

    Sort and sweep in time: after sorting by release, the partners of flight k are the flights
    released in [R_k, R_k + T_k], found with one ``searchsorted``; memory follows the pairs
    that overlap, not the square of the flight count.
    """
    order = np.argsort(release_s, kind="stable")
    rel = release_s[order]
    end = rel + traj.duration_s[order]
    last = np.searchsorted(rel, end, side="right")
    counts = np.maximum(last - np.arange(len(rel)) - 1, 0)
    if counts.sum() > MAX_CHECKED_PAIRS:
        raise InputError(
            f"{int(counts.sum())} pairs of flights airborne together are more than a "
            f"conflict-free plan can check at once ({MAX_CHECKED_PAIRS}): split the schedule"
        )
    first = np.repeat(np.arange(len(rel)), counts)
    offset = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    second = first + 1 + offset
    return order[first], order[second]

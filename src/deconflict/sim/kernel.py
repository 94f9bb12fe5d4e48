"""Compiled numeric kernels: closest approach of linear motion, acceleration-limited speed,
and the per-step kinematics and separation loops.

The per-aircraft and per-pair work of every step runs here, compiled with
numba, because a step touches every airborne aircraft and every airborne pair
of every episode of the batch and a numpy expression of it spends most of its
time in temporary arrays and gathers. Kernels are pure: arrays in, arrays out
(or updated in place where the docstring says so); none of them knows about
files, ids or configuration objects. The scalar functions are the single
implementation of each formula; the array wrappers exist for callers and tests.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

WAITING, AIRBORNE, ARRIVED = 0, 1, 2
"""Flight status codes."""

_jit = numba.njit(cache=True, nogil=True)


class Approach(NamedTuple):
    """Closest approach of two points moving linearly over one interval."""

    distance_m: np.ndarray
    """Minimum distance over the interval [m]."""
    fraction: np.ndarray
    """Where in the interval it occurs, 0 = start, 1 = end [-]."""


class SpeedUpdate(NamedTuple):
    """Result of flying ``duration_s`` toward a target speed under an acceleration limit."""

    speed_mps: np.ndarray
    """Speed at the end of the interval [m/s]."""
    distance_m: np.ndarray
    """Arc length flown during the interval [m]."""


@_jit
def _closest(rx0: float, ry0: float, rx1: float, ry1: float) -> tuple[float, float]:
    """(min distance [m], fraction) of r(u) = r0 + u (r1 − r0), u ∈ [0, 1]."""
    wx = rx1 - rx0
    wy = ry1 - ry0
    ww = wx * wx + wy * wy
    u = 0.0
    if ww > 0.0:
        u = min(max(-(rx0 * wx + ry0 * wy) / ww, 0.0), 1.0)
    cx = rx0 + u * wx
    cy = ry0 + u * wy
    return np.sqrt(cx * cx + cy * cy), u


@_jit
def _accelerate(v: float, target: float, accel: float, duration: float) -> tuple[float, float]:
    """(end speed [m/s], distance [m]) accelerating at ±accel until the target, then holding."""
    gap = target - v
    t_acc = min(abs(gap) / accel, duration)
    v_end = v + np.sign(gap) * accel * t_acc
    return v_end, 0.5 * (v + v_end) * t_acc + v_end * (duration - t_acc)


@_jit
def _closest_array(r0: np.ndarray, r1: np.ndarray, d: np.ndarray, u: np.ndarray) -> None:
    for k in range(r0.shape[0]):
        d[k], u[k] = _closest(r0[k, 0], r0[k, 1], r1[k, 0], r1[k, 1])


@_jit
def _accelerate_array(
    v: np.ndarray,
    target: np.ndarray,
    accel: float,
    duration: np.ndarray,
    v_end: np.ndarray,
    dist: np.ndarray,
) -> None:
    for k in range(v.shape[0]):
        v_end[k], dist[k] = _accelerate(v[k], target[k], accel, duration[k])


def closest_approach(rel_start: np.ndarray, rel_end: np.ndarray) -> Approach:
    """Minimum of |r(u)| for r(u) = rel_start + u (rel_end − rel_start), u ∈ [0, 1].

    Args:
        rel_start: relative position at the interval start, shape (..., 2) [m].
        rel_end: relative position at the interval end, shape (..., 2) [m].
    """
    r0, r1 = np.broadcast_arrays(np.asarray(rel_start, float), np.asarray(rel_end, float))
    shape = r0.shape[:-1]
    d = np.empty(int(np.prod(shape)))
    u = np.empty_like(d)
    _closest_array(
        np.ascontiguousarray(r0.reshape(-1, 2)), np.ascontiguousarray(r1.reshape(-1, 2)), d, u
    )
    return Approach(d.reshape(shape), u.reshape(shape))


def accelerate(
    speed_mps: np.ndarray, target_mps: np.ndarray, accel_mps2: float, duration_s: np.ndarray
) -> SpeedUpdate:
    """Exact end speed and distance when accelerating at ±``accel_mps2`` toward the target."""
    v, tgt, dur = np.broadcast_arrays(
        np.asarray(speed_mps, float), np.asarray(target_mps, float), np.asarray(duration_s, float)
    )
    shape = v.shape
    v_end = np.empty(v.size)
    dist = np.empty(v.size)
    _accelerate_array(
        v.ravel().copy(), tgt.ravel().copy(), float(accel_mps2), dur.ravel().copy(), v_end, dist
    )
    return SpeedUpdate(v_end.reshape(shape), dist.reshape(shape))


@_jit
def _leg_at(cum: np.ndarray, r: int, n_legs: int, s: float) -> int:
    leg = 0
    while leg < n_legs - 1 and cum[r, leg + 1] <= s:
        leg += 1
    return leg


@_jit
def advance_kernel(
    t: float,
    dt: float,
    accel: float,
    status: np.ndarray,
    release: np.ndarray,
    route: np.ndarray,
    cruise: np.ndarray,
    s: np.ndarray,
    v: np.ndarray,
    target: np.ndarray,
    xy: np.ndarray,
    depart: np.ndarray,
    arrive: np.ndarray,
    vertices: np.ndarray,
    cum: np.ndarray,
    length: np.ndarray,
    n_legs: np.ndarray,
    mark: np.ndarray,
    mark_t: np.ndarray,
    active: np.ndarray,
    t_start: np.ndarray,
    t_kink: np.ndarray,
    t_end: np.ndarray,
    p_start: np.ndarray,
    p_kink: np.ndarray,
    flown: np.ndarray,
    stays: np.ndarray,
) -> tuple[int, int]:
    """Move every flight through [t, t + dt]; update state in place and fill the step paths.

    Flights whose release falls in the step depart at that instant, at cruise
    speed, from their origin. Each airborne flight accelerates toward its
    target (exactly, see :func:`accelerate`) and moves along its route at its
    step-average speed; a passed waypoint becomes the path's kink, the
    destination ends it (the flight is then removed). ``xy`` holds the
    position at the path's end afterwards. ``mark_t`` records, once, the time
    a flight first reaches arc length ``mark[route]`` (the end of the paper
    basis' flight hours). Returns (flights airborne during the step, flights
    not yet arrived after it).
    """
    batch, n_max = status.shape
    n_active = 0
    n_remaining = 0
    for b in range(batch):
        for n in range(n_max):
            st = status[b, n]
            ts = 0.0
            if st == WAITING and release[b, n] < t + dt:
                ts = min(max(release[b, n] - t, 0.0), dt)
                r = route[b, n]
                status[b, n] = AIRBORNE
                s[b, n] = 0.0
                v[b, n] = cruise[b, n]
                target[b, n] = cruise[b, n]
                depart[b, n] = t + ts
                xy[b, n, 0] = vertices[r, 0, 0]
                xy[b, n, 1] = vertices[r, 0, 1]
            elif st != AIRBORNE:
                active[b, n] = False
                n_remaining += st == WAITING
                continue
            n_active += 1
            r = route[b, n]
            nl = n_legs[r]
            s0 = s[b, n]
            duration = dt - ts
            v1, dist = _accelerate(v[b, n], target[b, n], accel, duration)
            v_mean = dist / duration
            s1 = s0 + dist
            te = dt
            arrived = s1 >= length[r]
            if arrived:
                te = ts + (length[r] - s0) / v_mean
                s1 = length[r]
            leg0 = _leg_at(cum, r, nl, s0)
            leg1 = _leg_at(cum, r, nl, s1)
            # position at s1 on its leg
            along = s1 - cum[r, leg1]
            seg = cum[r, leg1 + 1] - cum[r, leg1]
            x1 = vertices[r, leg1, 0] + along / seg * (
                vertices[r, leg1 + 1, 0] - vertices[r, leg1, 0]
            )
            y1 = vertices[r, leg1, 1] + along / seg * (
                vertices[r, leg1 + 1, 1] - vertices[r, leg1, 1]
            )
            active[b, n] = True
            t_start[b, n] = ts
            p_start[b, n, 0] = xy[b, n, 0]
            p_start[b, n, 1] = xy[b, n, 1]
            if leg1 > leg0:  # passed the waypoint that ends leg0 (legs are longer than one step)
                t_kink[b, n] = ts + (cum[r, leg0 + 1] - s0) / v_mean
                p_kink[b, n, 0] = vertices[r, leg0 + 1, 0]
                p_kink[b, n, 1] = vertices[r, leg0 + 1, 1]
            else:
                t_kink[b, n] = te
                p_kink[b, n, 0] = x1
                p_kink[b, n, 1] = y1
            if np.isnan(mark_t[b, n]) and s1 >= mark[r]:
                mark_t[b, n] = t + ts + max(mark[r] - s0, 0.0) / v_mean
            t_end[b, n] = te
            flown[b, n] = s1 - s0
            stays[b, n] = not arrived
            s[b, n] = s1
            v[b, n] = v1
            xy[b, n, 0] = x1
            xy[b, n, 1] = y1
            if arrived:
                status[b, n] = ARRIVED
                arrive[b, n] = t + te
            else:
                n_remaining += 1
    return n_active, n_remaining


@_jit
def _path_at(
    tq: float,
    t0: float,
    tk: float,
    t1: float,
    x0: float,
    y0: float,
    xk: float,
    yk: float,
    x1: float,
    y1: float,
) -> tuple[float, float]:
    """Point at time ``tq`` of the two-piece path (t0, p0) -> (tk, pk) -> (t1, p1)."""
    if tq <= tk:
        u = (tq - t0) / (tk - t0) if tk > t0 else 1.0
        u = min(max(u, 0.0), 1.0)
        return x0 + u * (xk - x0), y0 + u * (yk - y0)
    u = (tq - tk) / (t1 - tk) if t1 > tk else 0.0
    u = min(max(u, 0.0), 1.0)
    return xk + u * (x1 - xk), yk + u * (y1 - yk)


@_jit
def _flight_at(
    tq: float,
    b: int,
    n: int,
    t_start: np.ndarray,
    t_kink: np.ndarray,
    t_end: np.ndarray,
    p_start: np.ndarray,
    p_kink: np.ndarray,
    p_end: np.ndarray,
) -> tuple[float, float]:
    """Point at time ``tq`` of flight (episode ``b``, slot ``n``)'s step path."""
    return _path_at(
        tq,
        t_start[b, n],
        t_kink[b, n],
        t_end[b, n],
        p_start[b, n, 0],
        p_start[b, n, 1],
        p_kink[b, n, 0],
        p_kink[b, n, 1],
        p_end[b, n, 0],
        p_end[b, n, 1],
    )


@_jit
def pair_closest(
    b: int,
    i: int,
    j: int,
    t_start: np.ndarray,
    t_kink: np.ndarray,
    t_end: np.ndarray,
    p_start: np.ndarray,
    p_kink: np.ndarray,
    p_end: np.ndarray,
) -> tuple[float, float, float, bool]:
    """Exact closest approach of flights i and j of episode b within the step.

    Returns (min distance [m], its time [s, from step start], distance at the
    end of the common time [m], whether the two were airborne at a common time).
    """
    lo = max(t_start[b, i], t_start[b, j])
    hi = min(t_end[b, i], t_end[b, j])
    overlap = lo <= hi
    if not overlap:
        hi = lo
    ci = min(max(t_kink[b, i], lo), hi)
    cj = min(max(t_kink[b, j], lo), hi)
    knots = (lo, min(ci, cj), max(ci, cj), hi)
    best_d = np.inf
    best_t = lo
    rx_prev = 0.0
    ry_prev = 0.0
    for k in range(4):
        tq = knots[k]
        xi, yi = _flight_at(tq, b, i, t_start, t_kink, t_end, p_start, p_kink, p_end)
        xj, yj = _flight_at(tq, b, j, t_start, t_kink, t_end, p_start, p_kink, p_end)
        rx = xi - xj
        ry = yi - yj
        if k > 0:
            d, u = _closest(rx_prev, ry_prev, rx, ry)
            if d < best_d:
                best_d = d
                best_t = knots[k - 1] + u * (tq - knots[k - 1])
        rx_prev = rx
        ry_prev = ry
    return best_d, best_t, np.sqrt(rx_prev * rx_prev + ry_prev * ry_prev), overlap


@_jit
def separation_kernel(
    step: int,
    t0: float,
    thresholds: np.ndarray,
    margin: float,
    active: np.ndarray,
    t_start: np.ndarray,
    t_kink: np.ndarray,
    t_end: np.ndarray,
    p_start: np.ndarray,
    p_kink: np.ndarray,
    p_end: np.ndarray,
    flown: np.ndarray,
    stays: np.ndarray,
    inside: np.ndarray,
    first_step: np.ndarray,
    min_d: np.ndarray,
    t_min: np.ndarray,
    instant: np.ndarray,
) -> tuple[np.ndarray, int]:
    """Track every pair's encounters through one step; update encounter state in place.

    ``inside``, ``first_step``, ``min_d``, ``t_min`` have shape (batch, P, levels)
    with P the pairs (i < j) in ``triu_indices(n_max, 1)`` order. Encounters
    that end in this step are returned as rows (episode, pair, level), with the
    number of pairs examined exactly. ``instant`` (batch, levels) is overwritten
    with the number of pairs inside each threshold at the step's end instant
    (both still airborne): the sampled-instant counts of the paper basis.
    """
    batch, n_max = active.shape
    n_levels = thresholds.shape[0]
    broad = thresholds[0] + margin
    idx = np.empty(n_max, dtype=np.int64)
    ended = np.empty((64, 3), dtype=np.int64)
    n_ended = 0
    n_exact = 0
    instant[:] = 0
    for b in range(batch):
        m = 0
        for n in range(n_max):
            if active[b, n]:
                idx[m] = n
                m += 1
        for a in range(m):
            i = idx[a]
            xi = p_end[b, i, 0]
            yi = p_end[b, i, 1]
            for c in range(a + 1, m):
                j = idx[c]
                dx = xi - p_end[b, j, 0]
                dy = yi - p_end[b, j, 1]
                reach = broad + flown[b, i] + flown[b, j]
                if dx * dx + dy * dy >= reach * reach:
                    continue  # no point of either path comes within the largest threshold
                n_exact += 1
                dist, tm, d_end, overlap = pair_closest(
                    b, i, j, t_start, t_kink, t_end, p_start, p_kink, p_end
                )
                if not overlap:
                    continue
                p = i * n_max - i * (i + 1) // 2 + j - i - 1
                both_stay = stays[b, i] and stays[b, j]
                for lv in range(n_levels):
                    if dist >= thresholds[lv]:
                        break  # thresholds decrease: no deeper level is reached either
                    if both_stay and d_end < thresholds[lv]:
                        instant[b, lv] += 1
                    if not inside[b, p, lv]:
                        first_step[b, p, lv] = step
                        min_d[b, p, lv] = np.inf
                    if dist < min_d[b, p, lv]:
                        min_d[b, p, lv] = dist
                        t_min[b, p, lv] = t0 + tm
                    still = both_stay and d_end < thresholds[lv]
                    inside[b, p, lv] = still
                    if not still:
                        if n_ended == ended.shape[0]:
                            grown = np.empty((2 * n_ended, 3), dtype=np.int64)
                            grown[:n_ended] = ended
                            ended = grown
                        ended[n_ended, 0] = b
                        ended[n_ended, 1] = p
                        ended[n_ended, 2] = lv
                        n_ended += 1
    return ended[:n_ended], n_exact


@_jit
def collision_kernel(
    threshold: float,
    margin: float,
    active: np.ndarray,
    t_start: np.ndarray,
    t_kink: np.ndarray,
    t_end: np.ndarray,
    p_start: np.ndarray,
    p_kink: np.ndarray,
    p_end: np.ndarray,
    flown: np.ndarray,
) -> np.ndarray:
    """Every pair that comes within ``threshold`` (the MAC distance) in the step.

    Returns rows (episode, i, j, time of closest approach from the step start
    [s]) as floats, shape (k, 4). The same broad phase as
    :func:`separation_kernel`, with the MAC threshold, so it rarely reaches
    the exact test.
    """
    batch, n_max = active.shape
    idx = np.empty(n_max, dtype=np.int64)
    hits = np.empty((8, 4))
    n_hits = 0
    for b in range(batch):
        m = 0
        for n in range(n_max):
            if active[b, n]:
                idx[m] = n
                m += 1
        for a in range(m):
            i = idx[a]
            for c in range(a + 1, m):
                j = idx[c]
                dx = p_end[b, i, 0] - p_end[b, j, 0]
                dy = p_end[b, i, 1] - p_end[b, j, 1]
                reach = threshold + margin + flown[b, i] + flown[b, j]
                if dx * dx + dy * dy >= reach * reach:
                    continue
                dist, tm, _, overlap = pair_closest(
                    b, i, j, t_start, t_kink, t_end, p_start, p_kink, p_end
                )
                if not overlap or dist >= threshold:
                    continue
                if n_hits == hits.shape[0]:
                    grown = np.empty((2 * n_hits, 4))
                    grown[:n_hits] = hits
                    hits = grown
                hits[n_hits, 0] = b
                hits[n_hits, 1] = i
                hits[n_hits, 2] = j
                hits[n_hits, 3] = tm
                n_hits += 1
    return hits[:n_hits]


@_jit
def truncate_paths(
    rows: np.ndarray,
    t_cut: np.ndarray,
    t_start: np.ndarray,
    t_kink: np.ndarray,
    t_end: np.ndarray,
    p_start: np.ndarray,
    p_kink: np.ndarray,
    p_end: np.ndarray,
    stays: np.ndarray,
) -> None:
    """End the step paths of flights (episode, slot) ``rows`` at times ``t_cut`` [s], in place."""
    for k in range(rows.shape[0]):
        b = rows[k, 0]
        n = rows[k, 1]
        tc = min(max(t_cut[k], t_start[b, n]), t_end[b, n])
        x, y = _flight_at(tc, b, n, t_start, t_kink, t_end, p_start, p_kink, p_end)
        if t_kink[b, n] > tc:
            t_kink[b, n] = tc
            p_kink[b, n, 0] = x
            p_kink[b, n, 1] = y
        t_end[b, n] = tc
        p_end[b, n, 0] = x
        p_end[b, n, 1] = y
        stays[b, n] = False

"""Sparse exact separation: a uniform-grid broad phase over the airborne aircraft, and pair
state kept only for the pairs that are inside a threshold.

Why a grid, not sort-and-sweep. A pair can only come within the largest threshold in a step
if the end points of its two step paths are closer than ``broad + flown_i + flown_j`` (no point
of a path is farther from its end than the distance flown). With cells of side ``h = broad +
2 max(flown)`` every such pair lies in the same or an adjacent cell, so each aircraft is tested
against the aircraft of at most 9 cells (4.5 on average, each pair once). Sort-and-sweep along
one axis tests every aircraft in a strip of width ``h`` across the whole city: on a corridor
network, where traffic concentrates on lines, a corridor along the sweep axis puts all its
aircraft in each other's strip and the sweep degrades towards the dense O(m²) loop. The grid
does not depend on orientation. Cells are found by sorting the aircraft by cell key
(O(m log m)) and sweeping pointers along the sorted keys, so no grid array is allocated and
the city's extent does not matter. Below :data:`GRID_MIN_AIRBORNE` aircraft in an episode
the plain double loop is faster than building the grid and is used instead; both give the
same pairs, since the exact reach test decides either way.

Pair state. Every encounter that is open at the end of a step involves two aircraft that
were inside the threshold at that instant, so the next step's broad phase finds the pair
again (its distance at the step start is below the threshold). The state of open encounters
is therefore a short list, sorted by pair key ``(episode·F + flight_a)·F + flight_b`` (F the
flights per episode, flight_a < flight_b), merged each step with the sorted near pairs the
broad phase found. Memory follows the open encounters, not flights²; events come out in the
same order as the dense kernel's (episode, flight_a, flight_b, level).
"""

from __future__ import annotations

import numba
import numpy as np

from deconflict.sim.kernel import pair_closest

_jit = numba.njit(cache=True, nogil=True)

GRID_MIN_AIRBORNE = 48
"""Episodes with fewer aircraft active in a step use the double loop (measured faster)."""


@_jit
def _resize(buf: np.ndarray, n: int, size: int) -> np.ndarray:
    """A copy of ``buf`` with ``size`` rows, the first ``n`` kept."""
    out = np.empty((size,) + buf.shape[1:], dtype=buf.dtype)
    out[:n] = buf[:n]
    return out


@_jit
def candidate_pairs(
    b: int,
    idx: np.ndarray,
    m: int,
    p_end: np.ndarray,
    flown: np.ndarray,
    broad: float,
    out: np.ndarray,
) -> tuple[np.ndarray, int]:
    """Slot pairs (i, j) of episode ``b`` among the ``m`` active slots ``idx[:m]`` whose end
    points are closer than ``broad + flown_i + flown_j`` [m]; rows of ``out`` (grown as needed).

    Returns (buffer, number of pairs). Every pair is reported once.
    """
    # The helpers return a count and fill only what fits: a jitted function that returns an
    # array costs microseconds per call, more than the double loop over 30 aircraft.
    for _ in range(2):
        if m < GRID_MIN_AIRBORNE:
            n = _loop_pairs(b, idx, m, p_end, flown, broad, out)
        else:
            n = _grid_pairs(b, idx, m, p_end, flown, broad, out)
        if n <= out.shape[0]:
            break
        out = np.empty((2 * n, 2), dtype=np.int64)
    return out, n


@_jit
def _loop_pairs(
    b: int,
    idx: np.ndarray,
    m: int,
    p_end: np.ndarray,
    flown: np.ndarray,
    broad: float,
    out: np.ndarray,
) -> int:
    """:func:`candidate_pairs` by testing every pair (few aircraft); returns the count."""
    n = 0
    for a in range(m):
        i = idx[a]
        for c in range(a + 1, m):
            j = idx[c]
            dx = p_end[b, i, 0] - p_end[b, j, 0]
            dy = p_end[b, i, 1] - p_end[b, j, 1]
            reach = broad + flown[b, i] + flown[b, j]
            if dx * dx + dy * dy < reach * reach:
                if n < out.shape[0]:
                    out[n, 0] = i
                    out[n, 1] = j
                n += 1
    return n


@_jit
def _grid_pairs(
    b: int,
    idx: np.ndarray,
    m: int,
    p_end: np.ndarray,
    flown: np.ndarray,
    broad: float,
    out: np.ndarray,
) -> int:
    """:func:`candidate_pairs` through the uniform grid (many aircraft); returns the count."""
    n = 0
    f_max = 0.0
    for a in range(m):
        f_max = max(f_max, flown[b, idx[a]])
    h = (broad + 2.0 * f_max) * (1.0 + 1e-9) + 1e-6  # margin: float division near a cell edge
    cx = np.empty(m, dtype=np.int64)
    cy = np.empty(m, dtype=np.int64)
    for a in range(m):
        cx[a] = np.int64(np.floor(p_end[b, idx[a], 0] / h))
        cy[a] = np.int64(np.floor(p_end[b, idx[a], 1] / h))
    x0, y0 = cx.min(), cy.min()
    ny = cy.max() - y0 + 1
    key = (cx - x0) * ny + (cy - y0)
    order = np.argsort(key)
    sk = key[order]
    # The three range ends below only grow with the key, so they are found by pointers that
    # sweep forward once (O(m) in all) rather than by binary search.
    hi_own = 0
    lo_nb = 0
    hi_nb = 0
    for s in range(m):
        a = order[s]
        i = idx[a]
        k = sk[s]
        row = cy[a] - y0
        # Cells after this one in key order: (x, y+1) and (x+1, y-1 .. y+1), plus the rest
        # of this cell; cells before it see this aircraft from their side.
        lo_next = k + ny - 1 if row > 0 else k + ny
        hi_next = k + ny + 1 if row < ny - 1 else k + ny
        up = k + 1 if row < ny - 1 else k
        while hi_own < m and sk[hi_own] <= up:
            hi_own += 1
        while lo_nb < m and sk[lo_nb] < lo_next:
            lo_nb += 1
        hi_nb = max(hi_nb, lo_nb)
        while hi_nb < m and sk[hi_nb] <= hi_next:
            hi_nb += 1
        for t in range(s + 1, hi_own + hi_nb - lo_nb):
            u = t if t < hi_own else lo_nb + t - hi_own
            j = idx[order[u]]
            dx = p_end[b, i, 0] - p_end[b, j, 0]
            dy = p_end[b, i, 1] - p_end[b, j, 1]
            reach = broad + flown[b, i] + flown[b, j]
            if dx * dx + dy * dy < reach * reach:
                if n < out.shape[0]:
                    out[n, 0] = min(i, j)
                    out[n, 1] = max(i, j)
                n += 1
    return n


@_jit
def near_candidates(
    active: np.ndarray, p_end: np.ndarray, flown: np.ndarray, broad: float
) -> np.ndarray:
    """Slot pairs of every episode that may come within ``broad`` [m] in the step
    (:func:`candidate_pairs`): rows (episode, i, j), i < j, shape (k, 3).

    One list serves the collision pass and the separation pass of a step: a collision only
    shortens paths, so the pairs of the shortened paths that can come near are among these.
    """
    batch, n_slots = active.shape
    idx = np.empty(n_slots, dtype=np.int64)
    cand = np.empty((min(4 * n_slots + 64, 1 << 20), 2), dtype=np.int64)  # rarely regrown
    out = np.empty((256, 3), dtype=np.int64)
    n_out = 0
    for b in range(batch):
        m = 0
        for n in range(n_slots):
            if active[b, n]:
                idx[m] = n
                m += 1
        cand, n_cand = candidate_pairs(b, idx, m, p_end, flown, broad, cand)
        if n_out + n_cand > out.shape[0]:
            out = _resize(out, n_out, 2 * (n_out + n_cand))
        for c in range(n_cand):
            out[n_out, 0] = b
            out[n_out, 1] = cand[c, 0]
            out[n_out, 2] = cand[c, 1]
            n_out += 1
    return out[:n_out]


@_jit
def sparse_separation_kernel(
    step: int,
    t0: float,
    thresholds: np.ndarray,
    candidates: np.ndarray,
    flight: np.ndarray,
    n_flights: int,
    t_start: np.ndarray,
    t_kink: np.ndarray,
    t_end: np.ndarray,
    p_start: np.ndarray,
    p_kink: np.ndarray,
    p_end: np.ndarray,
    flown: np.ndarray,
    stays: np.ndarray,
    open_key: np.ndarray,
    open_inside: np.ndarray,
    open_first: np.ndarray,
    open_min: np.ndarray,
    open_tmin: np.ndarray,
    instant: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """One step of exact separation with sparse pair state (see the module docstring).

    ``candidates`` (k, 3) are the pairs of :func:`near_candidates` for the largest threshold.
    ``flight`` (batch, n_slots) is the flight index (within its episode) held by each slot.
    ``open_*`` are the open encounters after the previous step: keys (K,) sorted ascending,
    and per level (K, levels) the inside flag, first step, minimum distance [m] and its time
    [s]. ``instant`` (batch, levels) is overwritten as in the dense kernel.

    Returns (new open key, inside, first, min, tmin; ended episode, flight_a, flight_b,
    level, first step, min distance, its time; pairs examined exactly).
    """
    n_levels = thresholds.shape[0]
    n_cand = candidates.shape[0]
    near_key = np.empty(n_cand, dtype=np.int64)
    near_f = np.empty((n_cand, 3))  # dist [m], t of min [s], distance at the common end [m]
    near_stay = np.empty(n_cand, dtype=np.bool_)
    near_b = np.empty(n_cand, dtype=np.int64)
    n_near = 0
    instant[:] = 0
    for c in range(n_cand):
        b, i, j = candidates[c, 0], candidates[c, 1], candidates[c, 2]
        dist, tm, d_end, overlap = pair_closest(
            b, i, j, t_start, t_kink, t_end, p_start, p_kink, p_end
        )
        if not overlap or dist >= thresholds[0]:
            continue
        fa, fb = flight[b, i], flight[b, j]
        if fa > fb:
            fa, fb = fb, fa
        near_key[n_near] = (b * n_flights + fa) * n_flights + fb
        near_f[n_near, 0] = dist
        near_f[n_near, 1] = tm
        near_f[n_near, 2] = d_end
        near_stay[n_near] = stays[b, i] and stays[b, j]
        near_b[n_near] = b
        n_near += 1
    order = np.argsort(near_key[:n_near])
    n_open = open_key.shape[0]
    cap = n_open + n_near
    new_key = np.empty(cap, dtype=np.int64)
    new_inside = np.zeros((cap, n_levels), dtype=np.bool_)
    new_first = np.zeros((cap, n_levels), dtype=np.int64)
    new_min = np.full((cap, n_levels), np.inf)
    new_tmin = np.zeros((cap, n_levels))
    e_int = np.empty((max(n_near * n_levels, 1), 5), dtype=np.int64)  # b, fa, fb, lv, first
    e_flt = np.empty((max(n_near * n_levels, 1), 2))  # min distance [m], its time [s]
    n_new = 0
    n_end = 0
    p = 0
    for q in range(n_near + 1):
        key = near_key[order[q]] if q < n_near else np.iinfo(np.int64).max
        while p < n_open and open_key[p] < key:  # open, not found again: carried unchanged
            new_key[n_new] = open_key[p]
            for lv in range(n_levels):
                new_inside[n_new, lv] = open_inside[p, lv]
                new_first[n_new, lv] = open_first[p, lv]
                new_min[n_new, lv] = open_min[p, lv]
                new_tmin[n_new, lv] = open_tmin[p, lv]
            n_new += 1
            p += 1
        if q == n_near:
            break
        k = order[q]
        new_key[n_new] = key
        if p < n_open and open_key[p] == key:
            for lv in range(n_levels):
                new_inside[n_new, lv] = open_inside[p, lv]
                new_first[n_new, lv] = open_first[p, lv]
                new_min[n_new, lv] = open_min[p, lv]
                new_tmin[n_new, lv] = open_tmin[p, lv]
            p += 1
        b = near_b[k]
        dist, tm, d_end = near_f[k, 0], near_f[k, 1], near_f[k, 2]
        both_stay = near_stay[k]
        for lv in range(n_levels):
            if dist >= thresholds[lv]:
                break  # thresholds decrease: no deeper level is reached either
            still = both_stay and d_end < thresholds[lv]
            if still:
                instant[b, lv] += 1
            if not new_inside[n_new, lv]:
                new_first[n_new, lv] = step
                new_min[n_new, lv] = np.inf
            if dist < new_min[n_new, lv]:
                new_min[n_new, lv] = dist
                new_tmin[n_new, lv] = t0 + tm
            new_inside[n_new, lv] = still
            if not still:
                rest = key - b * n_flights * n_flights
                e_int[n_end, 0] = b
                e_int[n_end, 1] = rest // n_flights
                e_int[n_end, 2] = rest % n_flights
                e_int[n_end, 3] = lv
                e_int[n_end, 4] = new_first[n_new, lv]
                e_flt[n_end, 0] = new_min[n_new, lv]
                e_flt[n_end, 1] = new_tmin[n_new, lv]
                n_end += 1
        kept = False
        for lv in range(n_levels):
            kept |= new_inside[n_new, lv]
        if kept:
            n_new += 1
    return (
        new_key[:n_new].copy(),
        new_inside[:n_new].copy(),
        new_first[:n_new].copy(),
        new_min[:n_new].copy(),
        new_tmin[:n_new].copy(),
        e_int[:n_end].copy(),
        e_flt[:n_end].copy(),
        n_cand,
    )


@_jit
def sparse_collision_kernel(
    threshold: float,
    margin: float,
    candidates: np.ndarray,
    t_start: np.ndarray,
    t_kink: np.ndarray,
    t_end: np.ndarray,
    p_start: np.ndarray,
    p_kink: np.ndarray,
    p_end: np.ndarray,
    flown: np.ndarray,
) -> np.ndarray:
    """Every candidate pair (:func:`near_candidates`) that comes within ``threshold`` (the
    MAC distance) in the step: rows (episode, i, j, time of closest approach [s]) as floats,
    shape (k, 4), i < j; the rows of :func:`~deconflict.sim.kernel.collision_kernel`, in
    candidate order (the caller sorts)."""
    hits = np.empty((8, 4))
    n_hits = 0
    for c in range(candidates.shape[0]):
        b, i, j = candidates[c, 0], candidates[c, 1], candidates[c, 2]
        dx = p_end[b, i, 0] - p_end[b, j, 0]
        dy = p_end[b, i, 1] - p_end[b, j, 1]
        reach = threshold + margin + flown[b, i] + flown[b, j]
        if dx * dx + dy * dy >= reach * reach:
            continue
        dist, tm, _, overlap = pair_closest(b, i, j, t_start, t_kink, t_end, p_start, p_kink, p_end)
        if not overlap or dist >= threshold:
            continue
        if n_hits == hits.shape[0]:
            hits = _resize(hits, n_hits, 2 * n_hits)
        hits[n_hits, 0] = b
        hits[n_hits, 1] = i
        hits[n_hits, 2] = j
        hits[n_hits, 3] = tm
        n_hits += 1
    return hits[:n_hits]

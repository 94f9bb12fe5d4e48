"""The DCB MILP on candidate release times: a network-like model with a near-exact LP bound.

Only window boundaries matter, and per origin the departure order is fixed. So in
some optimal plan every release is a *candidate*: the flight's earliest release, a
window start at one of its resources (R = kW − T_{f,p}), or its predecessor's
candidate + Δ (a flight held back only by the one before it). Per flight f with
sorted candidates c_0 < c_1 < ..., binaries u_{f,q} = [R_f ≥ c_q] (u_{f,0} = 1) give

    R_f = c_0 + Σ_q (c_q − c_{q−1}) u_{f,q}                  (objective: Σ R_f − S_f)
    u_{f,q+1} ≤ u_{f,q}                                       (unary)
    u_{g,q'} ≥ u_{f,q}, c'_{q'} = c_q + Δ                      (g follows f at its origin)
    Σ_f (u_{f,first q in window k} − u_{f,first q after k}) ≤ C_p  (capacity of window k at p)

Every row but capacity is a difference of two binaries, so each origin's own
polytope is integral: the LP relaxation prices every origin's chain exactly and is
only relaxed where origins share a window. The paper's bilinear window constraints
(R + T − B_n) ω ≥ 0 ... ≤ W disappear: a candidate's windows are known in advance.

**Minimum spacing s at resources** (``min_spacing_s``). Consecutive passages at p at least s
apart is the same as: every half-open interval [τ, τ + s) holds at most one passage at p. It
suffices to take τ at the candidate passage times (two passages closer than s both lie in the
interval that starts at the earlier one), and for each flight the candidates passing p inside
[τ, τ + s) are a run q ∈ [a, b) of its sorted candidates, so each interval is one packing row

    Σ_f (u_{f,a_f(τ)} − u_{f,b_f(τ)}) ≤ 1                   (spacing at p from τ)

of the capacity rows' shape (a window of length s and capacity 1, sliding). These are clique
inequalities of the conflict graph of (flight, release) pairs: the LP relaxation stays tight
(big-M disjunctions with one ordering binary per pair, the alternative, relax to nothing and
leave the search to branching). A row is kept only where a new passage enters the interval
(the others are contained in the row before them). Spacing makes a flight wait behind
another flight's passage, at R_g + T_{g,p} − T_{f,p} + s: such times chain across flights
without end, so with spacing the candidates also hold every multiple of
:data:`SPACING_GRID_S` in the range, and the releases of given plans (``anchors``: the
heuristic's and the incumbent's, so a warm start is always a point of the model). The
optimum is then exact on that set of release times; what the continuous optimum could still
gain is bounded by the lower bounds of :mod:`.bounds` and :mod:`.lagrangian` (they ignore the
grid), and the solve reports both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from deconflict.strategic.highs import MilpModel
from deconflict.strategic.problem import DCBProblem, window_index
from deconflict.strategic.ranges import WindowRanges

MERGE_S = 1e-7
"""Candidates closer than this are one [s] (float noise of different constructions)."""
SPACING_GRID_S = 1.0
"""Step of the release grid added to the candidates when a minimum spacing is planned [s]."""


@dataclass(frozen=True)
class CandidateModel:
    """The MILP and the map between its columns and release times."""

    model: MilpModel
    """Columns u_{f,q} for q ≥ 1, flight by flight."""
    candidates: tuple[np.ndarray, ...]
    """Sorted candidate releases per flight [s]."""
    first_col: np.ndarray
    """Column of u_{f,1} per flight, shape (n,) [int]."""
    capacity_rows: np.ndarray
    """(row, resource, window) of every capacity row, shape (m, 3) [int]."""

    @property
    def columns(self) -> int:
        """Binaries in the model."""
        return int(self.model.cost.size)

    def encode(self, release_s: np.ndarray) -> np.ndarray:
        """Column values of a plan whose releases are candidates (or just above one)."""
        x = np.zeros(self.columns)
        for f, cands in enumerate(self.candidates):
            q = int(np.searchsorted(cands, release_s[f] + MERGE_S, side="right")) - 1
            x[self.first_col[f] : self.first_col[f] + max(q, 0)] = 1.0
        return x

    def decode(self, x: np.ndarray) -> np.ndarray:
        """Releases of a solution, shape (n,) [s]."""
        out = np.empty(len(self.candidates))
        for f, cands in enumerate(self.candidates):
            q = int(round(float(np.sum(x[self.first_col[f] : self.first_col[f] + cands.size - 1]))))
            out[f] = cands[q]
        return out


def candidate_releases(
    problem: DCBProblem,
    ranges: WindowRanges,
    limit: int | None = None,
    anchors: Sequence[np.ndarray] = (),
    grid_s: float = SPACING_GRID_S,
) -> tuple[np.ndarray, ...] | None:
    """Sorted candidate releases per flight inside ``ranges`` (see the module docstring).

    With a minimum spacing, every multiple of ``grid_s`` and the release of each plan of
    ``anchors`` (shape (n,) [s] each) inside the range is a candidate too.

    Returns None as soon as more than ``limit`` binaries (candidates beyond each flight's
    first) would be needed.
    """
    w, delta = problem.window_s, problem.separation_s
    spaced = problem.min_spacing_s > 0
    out: list[np.ndarray] = [np.empty(0)] * len(problem)
    total = 0
    for seq in problem.sequences:
        prev: np.ndarray | None = None
        for f in seq:
            lo, hi = float(ranges.release_lo_s[f]), float(ranges.release_hi_s[f])
            parts = [np.array([lo])]
            if spaced:
                parts.append(
                    np.arange(math.ceil(lo / grid_s), math.floor(hi / grid_s) + 1) * grid_s
                )
                parts += [np.asarray(a, dtype=float)[[f]] for a in anchors]
            for j in np.flatnonzero(problem.passes[f]):
                # The windows after lo's that :func:`window_index` (tolerance included) puts
                # in [lo, hi], each from its start; a start just past hi by float noise is hi,
                # which already counts in that window, so the model and the verifier agree.
                eta = float(problem.eta_s[f, j])
                k = np.arange(
                    int(window_index(lo + eta, w)) + 1, int(window_index(hi + eta, w)) + 1
                )
                parts.append(np.clip(k * w - eta, lo, hi))
            if prev is not None:
                shifted = prev + delta
                parts.append(shifted[(shifted >= lo) & (shifted <= hi)])
            v = np.unique(np.concatenate(parts))
            v = v[(v >= lo) & (v <= hi)]
            v = v[np.concatenate([[True], np.diff(v) > MERGE_S])]
            total += v.size - 1
            if limit is not None and total > limit:
                return None
            out[int(f)] = v
            prev = v
    return tuple(out)


def count_candidates(
    problem: DCBProblem, ranges: WindowRanges, limit: int, anchors: Sequence[np.ndarray] = ()
) -> int | None:
    """Binaries the model over ``ranges`` needs, or None when more than ``limit``."""
    cands = candidate_releases(problem, ranges, limit, anchors)
    return None if cands is None else sum(c.size - 1 for c in cands)


class _Rows:
    """Sparse rows in coordinate form; a term's column -1 is the constant 1, -2 the constant 0."""

    def __init__(self) -> None:
        self.r: list[np.ndarray] = []
        self.c: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.lo: list[float] = []
        self.hi: list[float] = []

    def add(self, cols: np.ndarray, coefs: np.ndarray, lo: float, hi: float) -> bool:
        """Add lo ≤ Σ coefs·u ≤ hi; False when every term is a constant (no row added)."""
        const = float(np.sum(coefs[cols == -1]))
        keep = cols >= 0
        if not keep.any():
            if not lo - 1e-9 <= const <= hi + 1e-9:
                raise AssertionError("a constant row of the DCB model is violated")
            return False
        row = len(self.lo)
        self.r.append(np.full(int(keep.sum()), row))
        self.c.append(cols[keep])
        self.v.append(coefs[keep])
        self.lo.append(lo - const)
        self.hi.append(hi - const)
        return True

    def add_pairs(self, a: np.ndarray, b: np.ndarray, lo: float, hi: float) -> None:
        """Rows lo ≤ u_a − u_b ≤ hi for column pairs (vectorised; both columns real)."""
        m = a.size
        first = len(self.lo)
        self.r.append(np.repeat(np.arange(first, first + m), 2))
        self.c.append(np.stack([a, b], axis=1).ravel())
        self.v.append(np.tile([1.0, -1.0], m))
        self.lo += [lo] * m
        self.hi += [hi] * m

    def matrix(self, n_cols: int) -> sparse.csc_matrix:
        if not self.lo:
            return sparse.csc_matrix((0, n_cols))
        return sparse.csc_matrix(
            (np.concatenate(self.v), (np.concatenate(self.r), np.concatenate(self.c))),
            shape=(len(self.lo), n_cols),
        )


def _col(first: int | np.ndarray, size: int | np.ndarray, q: np.ndarray) -> np.ndarray:
    """Column of u_{f,q} (flight with ``size`` candidates), -1 for q ≤ 0, -2 for q ≥ size."""
    return np.where(q <= 0, -1, np.where(q >= size, -2, first + q - 1))


def build_candidate_model(
    problem: DCBProblem,
    ranges: WindowRanges,
    candidates: tuple[np.ndarray, ...] | None = None,
    anchors: Sequence[np.ndarray] = (),
) -> CandidateModel:
    """The MILP over the candidates inside ``ranges`` (or over ``candidates``, a subset that
    still holds an optimal plan: a flight's successor then takes its next candidate up)."""
    cands = (
        candidates if candidates is not None else candidate_releases(problem, ranges, None, anchors)
    )
    assert cands is not None
    sizes = np.array([c.size for c in cands])
    first = np.concatenate([[0], np.cumsum(sizes - 1)[:-1]])
    n_cols = int(np.sum(sizes - 1))
    cost = np.concatenate([np.diff(c) for c in cands]) if n_cols else np.zeros(0)
    upper = np.ones(n_cols)
    lower = np.zeros(n_cols)
    rows = _Rows()
    for f, c in enumerate(cands):
        q = np.arange(1, c.size - 1)
        rows.add_pairs(first[f] + q - 1, first[f] + q, 0.0, math.inf)  # u_q ≥ u_{q+1}
    for seq in problem.sequences:
        for f, g in zip(seq[:-1], seq[1:], strict=True):
            _precedence(problem, cands, first, int(f), int(g), rows, lower, upper)
    cap_rows: list[tuple[int, int, int]] = []
    for j in range(len(problem.resource_ids)):
        _capacity(problem, cands, first, j, rows, cap_rows)
        if problem.min_spacing_s > 0:
            _spacing(problem, cands, first, j, rows)
    offset = float(sum(c[0] for c in cands) - np.sum(problem.scheduled_s))
    model = MilpModel(
        cost,
        lower,
        upper,
        np.ones(n_cols, dtype=bool),
        rows.matrix(n_cols),
        np.array(rows.lo),
        np.array(rows.hi),
        offset,
    )
    return CandidateModel(model, cands, first, np.array(cap_rows, dtype=np.int64).reshape(-1, 3))


def _precedence(
    problem: DCBProblem,
    cands: tuple[np.ndarray, ...],
    first: np.ndarray,
    f: int,
    g: int,
    rows: _Rows,
    lower: np.ndarray,
    upper: np.ndarray,
) -> None:
    """[R_f ≥ c_q] ⇒ [R_g ≥ c_q + Δ] for every candidate q of f (q = 0 included)."""
    cf, cg = cands[f], cands[g]
    target = np.searchsorted(cg, cf + problem.separation_s - MERGE_S)
    if target[0] >= cg.size:
        raise AssertionError("the ranges leave no room for Δ behind the first release")
    lower[first[g] : first[g] + target[0]] = 1.0  # R_g ≥ c_0(f) + Δ holds in every plan
    q = np.arange(1, cf.size)
    t = target[1:]
    dead = t >= cg.size
    upper[first[f] + q[dead] - 1] = 0.0  # f this late leaves g no candidate
    real = ~dead & (t > 0)
    rows.add_pairs(first[g] + t[real] - 1, first[f] + q[real] - 1, 0.0, math.inf)


def _capacity(
    problem: DCBProblem,
    cands: tuple[np.ndarray, ...],
    first: np.ndarray,
    j: int,
    rows: _Rows,
    index: list[tuple[int, int, int]],
) -> None:
    """Σ_f [f in window k at resource j] ≤ C_j for every window k that can overflow."""
    cols: dict[int, list[np.ndarray]] = {}
    for f in np.flatnonzero(problem.passes[:, j]):
        c = cands[f]
        ks = window_index(c + problem.eta_s[f, j], problem.window_s)
        uniq, start = np.unique(ks, return_index=True)
        stop = np.append(start[1:], c.size)
        into, leave = _col(first[f], c.size, start), _col(first[f], c.size, stop)
        for k, a, b in zip(uniq, into, leave, strict=True):
            cols.setdefault(int(k), []).append(np.array([a, b]))
    cap = float(problem.capacity[j])
    for k, members in cols.items():
        if len(members) <= cap:
            continue
        pairs = np.concatenate(members)
        coefs = np.tile([1.0, -1.0], len(members))
        if rows.add(pairs, coefs, -math.inf, cap):
            index.append((len(rows.lo) - 1, j, k))


def _spacing(
    problem: DCBProblem, cands: tuple[np.ndarray, ...], first: np.ndarray, j: int, rows: _Rows
) -> None:
    """At most one passage at resource j in [τ, τ + s) for every candidate passage time τ
    where a passage enters the interval (the module docstring)."""
    on = np.flatnonzero(problem.passes[:, j])
    passage = [cands[f] + problem.eta_s[f, j] for f in on]  # sorted, as the candidates
    if len(passage) < 2:
        return
    span = problem.min_spacing_s - MERGE_S  # passages s − MERGE_S apart pass verify_plan
    taus = np.unique(np.concatenate(passage))
    ends = np.searchsorted(taus, taus + span)
    taus = taus[np.concatenate([[True], ends[1:] > ends[:-1]])]
    a = np.stack([np.searchsorted(p, taus - MERGE_S) for p in passage])  # (flights, rows)
    b = np.stack([np.searchsorted(p, taus + span) for p in passage])
    sizes = np.array([p.size for p in passage])
    for i in range(taus.size):
        inside = np.flatnonzero(b[:, i] > a[:, i])
        if inside.size < 2:
            continue
        fl = on[inside]
        cols = np.stack(
            [
                _col(first[fl], sizes[inside], a[inside, i]),
                _col(first[fl], sizes[inside], b[inside, i]),
            ],
            axis=1,
        ).ravel()
        rows.add(cols, np.tile([1.0, -1.0], inside.size), -math.inf, 1.0)

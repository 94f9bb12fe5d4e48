"""Optimal DCB with HiGHS: local search on small exact models, then a proof.

1. The heuristic plan (:mod:`.heuristic`) is the first incumbent and gives, with
   :mod:`.bounds`, window ranges that hold every optimal plan.
2. Local search: the candidate MILP (:mod:`.timeindexed`) restricted to a few windows
   around the incumbent is solved exactly and re-centred on its answer until it stops
   improving; the margin widens once when it stalls.
3. Lower bounds that hold for the whole problem: the single-resource bound
   (:mod:`.bounds`) and the Lagrangian bound (:mod:`.lagrangian`), priced with the LP
   duals of a local model around the final incumbent.
4. Lagrangian fixing (:mod:`.fixing`) drops every candidate release over the proven
   ranges that no plan better than the incumbent can use; if the gap is still open
   and what is left fits ``milp_max_binaries``, HiGHS solves it from the incumbent, and
   its bound is then a bound of the whole problem too.

The plan returned is always the best one found; ``info`` states its gap against
the best proven lower bound, so a time limit never hides how far from optimal it is.

With a minimum spacing (``min_spacing_s``) the same search runs on the candidate model
with spacing rows (:mod:`.timeindexed`): the candidates add a release grid of
:data:`~.timeindexed.SPACING_GRID_S` and the heuristic's and incumbent's releases, the
ranges come from the delay budget alone (:mod:`.bounds`), and the bounds, which ignore the
spacing rows or keep them exactly, stay valid. ``optimal`` then means optimal over the
model's release times (``grid_s`` in ``info``); ``continuous_lower_bound_s`` is the bound
proven before the last model, which holds for releases at any instant.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from deconflict.strategic.bounds import single_resource_lower_bound
from deconflict.strategic.fixing import fix_candidates
from deconflict.strategic.heuristic import heuristic_releases
from deconflict.strategic.highs import solve_model
from deconflict.strategic.lagrangian import Prices, improve_bound
from deconflict.strategic.options import StrategicOptions
from deconflict.strategic.problem import DCBProblem
from deconflict.strategic.ranges import (
    WindowRanges,
    narrowed_by_time,
    narrowed_ranges,
    proven_ranges,
)
from deconflict.strategic.timeindexed import (
    SPACING_GRID_S,
    CandidateModel,
    build_candidate_model,
    candidate_releases,
    count_candidates,
)

log = logging.getLogger(__name__)

LOCAL_MARGINS = (1, 2)
"""Windows either side of the incumbent a local model may use, widened when search stalls."""

LAGRANGIAN_STEPS = 20
"""Subgradient steps spent on the Lagrangian bound at most."""

DUAL_MODEL_MAX = 200_000
"""Largest local model whose LP relaxation prices the Lagrangian bound (binaries)."""

FIXING_MAX = 2_000_000
"""Most candidate releases over the proven ranges that Lagrangian fixing will scan."""

LAGRANGIAN_MAX_S = 10.0
"""Time the subgradient steps may take at most [s], under a time limit only. Without one they
always take their :data:`LAGRANGIAN_STEPS`: a wall-clock cut would make the bound, the fixing
and so the optimum found among equal-delay plans depend on how busy the machine is (two
backends gave different tables on a loaded machine)."""

LOCAL_STEP_S = 2.0
"""Time one local model may take at most [s] (it only has to improve the incumbent), under a
time limit."""

LOCAL_STEP_NODES = 5_000
"""Branch-and-bound nodes one local model may take without a time limit. A node cap, not a
clock, so that the plan does not depend on how busy the machine is (the same seed gives the
same plan on any number of workers); on the paper's scenario local models close in far
fewer."""

SLICE_FLIGHTS = 60
"""Flights free in one local model of a large problem (stretches overlap by half)."""

SPACED_SLICE_FLIGHTS = 12
"""Flights free in one local model of a problem with spacing (its models are denser)."""

SPACED_MARGIN_S = 30.0
"""Half-width of a local model of a problem with spacing, per step of the margin [s]."""

SWEEP_GAIN = 1e-3
"""With spacing, a sweep of local models that gains less than this share of the total delay
ends the search at that margin (the grid lets sweeps creep down by a second at a time)."""

BOUND_SHARE = 0.35
"""Share of a time limit kept for the lower bounds and the proof after the local search."""


@dataclass
class _Search:
    """The incumbent, the best bound and the clock of one MILP solve."""

    problem: DCBProblem
    options: StrategicOptions
    incumbent: np.ndarray
    lower: float
    start: float = field(default_factory=time.perf_counter)
    timed_out: bool = False
    binaries: int = 0
    """Largest model solved so far."""

    heuristic: np.ndarray = field(default_factory=lambda: np.empty(0))
    """The first incumbent (a release set every model with spacing holds)."""

    @property
    def upper(self) -> float:
        return self.problem.total_delay_s(self.incumbent)

    @property
    def anchors(self) -> tuple[np.ndarray, ...]:
        """Plans whose releases the candidates must hold (spacing only: otherwise every plan
        the search meets is made of candidates already)."""
        if self.problem.min_spacing_s == 0:
            return ()
        return (self.heuristic, self.incumbent)

    def left_s(self) -> float:
        if self.options.time_limit_s is None:
            return math.inf
        return self.options.time_limit_s - (time.perf_counter() - self.start)

    def tolerance(self) -> float:
        """Float noise in a total delay [s]."""
        return 1e-9 * max(1.0, self.upper) + 1e-6

    def proven(self) -> bool:
        """Incumbent optimal (up to float noise)."""
        return self.upper - self.lower <= self.tolerance()

    def closed(self) -> bool:
        """Gap within the user's target."""
        return self.upper - self.lower <= self.options.mip_gap * self.upper + self.tolerance()

    def offer(self, release_s: np.ndarray) -> bool:
        """Keep ``release_s`` if it is better; True when it was."""
        better = self.problem.total_delay_s(release_s) < self.upper - 1e-9
        if better:
            self.incumbent = release_s
        return better

    def solve(
        self, cm: CandidateModel, step_limit_s: float, node_limit: int | None = None
    ) -> tuple[str, float]:
        """Solve ``cm`` from the incumbent within the time left (and ``node_limit`` nodes);
        returns (status, bound)."""
        limit = min(self.left_s(), step_limit_s)
        self.binaries = max(self.binaries, cm.columns)
        if limit <= 0:
            self.timed_out = True
            return "time_limit", -math.inf
        res = solve_model(
            cm.model,
            cm.encode(self.incumbent),
            time_limit_s=None if math.isinf(limit) else limit,
            mip_gap=self.options.mip_gap,
            target=self.lower + self.tolerance(),
            node_limit=node_limit,
        )
        log.debug("HiGHS %s after %d nodes, %.2f s", res.status, res.nodes, res.time_s)
        if res.x is not None:
            self.offer(cm.decode(res.x))
        if res.status == "time_limit" and self.left_s() <= 0:
            self.timed_out = True
        return res.status, res.bound


def _slices(s: _Search) -> list[np.ndarray | None]:
    """Flight masks of the local models: everything, or overlapping stretches in time."""
    n = len(s.problem)
    size = SPACED_SLICE_FLIGHTS if s.problem.min_spacing_s > 0 else SLICE_FLIGHTS
    if n <= size:
        return [None]
    order = np.argsort(s.incumbent, kind="stable")
    out: list[np.ndarray | None] = []
    for first in range(0, n - size // 2, size // 2):
        mask = np.zeros(n, dtype=bool)
        mask[order[first : first + size]] = True
        out.append(mask)
    return out


def _local_step(
    s: _Search, proven: WindowRanges, margin: int, free: np.ndarray | None, limit_s: float
) -> bool:
    """Solve one local model; False when it is too large to build."""
    if s.problem.min_spacing_s > 0:
        ranges = narrowed_by_time(s.problem, proven, s.incumbent, margin * SPACED_MARGIN_S, free)
    else:
        ranges = narrowed_ranges(s.problem, proven, s.incumbent, margin, free)
    if count_candidates(s.problem, ranges, s.options.milp_max_binaries, s.anchors) is None:
        return False
    cm = build_candidate_model(s.problem, ranges, anchors=s.anchors)
    before = s.upper
    if s.options.time_limit_s is None:  # no deadline: stop by work done, not by the clock
        s.solve(cm, math.inf, LOCAL_STEP_NODES)
    else:
        s.solve(cm, limit_s)
    log.debug(
        "local model ±%d windows, %d binaries: %.1f -> %.1f s", margin, cm.columns, before, s.upper
    )
    return True


def _local_search(s: _Search, proven: WindowRanges) -> None:
    """Re-centre small exact models on the incumbent until a sweep stops improving.

    Small problems are solved whole; large ones in overlapping stretches of
    ``SLICE_FLIGHTS`` flights (in release order), the others held at the incumbent.
    """
    for margin in LOCAL_MARGINS:
        while not s.closed():
            before = s.upper
            for free in _slices(s):
                step = s.left_s() - BOUND_SHARE * (s.options.time_limit_s or 0.0)
                if (
                    step <= 0
                    or s.closed()
                    or not _local_step(s, proven, margin, free, min(step, LOCAL_STEP_S))
                ):
                    return
            if s.upper >= before - 1e-9 - SWEEP_GAIN * s.upper * (s.problem.min_spacing_s > 0):
                break


def _lagrangian_lower(s: _Search, proven: WindowRanges) -> Prices | None:
    """Raise ``s.lower`` by the Lagrangian bound priced with the LP duals of a local model
    around the incumbent; returns the best prices (None when no LP could be solved)."""
    ranges = narrowed_ranges(s.problem, proven, s.incumbent, LOCAL_MARGINS[0])
    if (
        not s.problem.passes.any()
        or count_candidates(s.problem, ranges, DUAL_MODEL_MAX, s.anchors) is None
    ):
        return None
    cm = build_candidate_model(s.problem, ranges, anchors=s.anchors)
    left = s.left_s()
    lp = solve_model(cm.model, relax=True, time_limit_s=None if math.isinf(left) else 0.8 * left)
    if lp.row_dual is None:
        return None
    passes = s.problem.passes
    first = int(proven.lo[passes].min())
    values = np.zeros((len(s.problem.resource_ids), int(proven.hi[passes].max()) - first + 1))
    for row, j, k in cm.capacity_rows:
        values[j, k - first] = max(0.0, -float(lp.row_dual[row]))
    left = s.left_s()
    deadline = (
        math.inf if math.isinf(left) else time.perf_counter() + min(max(left, 0), LAGRANGIAN_MAX_S)
    )
    bound, prices = improve_bound(
        s.problem, Prices(first, values), proven, s.upper, LAGRANGIAN_STEPS, deadline
    )
    s.lower = max(s.lower, bound)
    log.debug("Lagrangian bound %.1f s at %.2f s", s.lower, time.perf_counter() - s.start)
    return prices


def _prove(s: _Search, prices: Prices | None) -> None:
    """Fix candidates by the Lagrangian prices, then solve what is left over proven ranges."""
    problem, options = s.problem, s.options
    proven = proven_ranges(problem, s.incumbent)
    cands = candidate_releases(problem, proven, FIXING_MAX, s.anchors)
    if cands is None:
        return
    if prices is not None:
        cands, bound = fix_candidates(problem, cands, prices, s.upper, s.tolerance())
        s.lower = max(s.lower, bound)
        log.debug("fixing left %d binaries, bound %.1f s", sum(c.size - 1 for c in cands), bound)
    if s.closed() or s.left_s() <= 0 or sum(c.size - 1 for c in cands) > options.milp_max_binaries:
        return
    status, bound = s.solve(build_candidate_model(problem, proven, cands), math.inf)
    if status == "optimal":
        s.lower = max(s.lower, s.upper if options.mip_gap == 0 else bound)
    elif math.isfinite(bound):
        s.lower = max(s.lower, bound)


def solve_milp(
    problem: DCBProblem, options: StrategicOptions
) -> tuple[np.ndarray, dict[str, float | str]]:
    """Optimal (or, on a time limit or size cap, best found) releases and diagnostics.

    Returns:
        Release per flight, shape (n,) [s], and ``info``: ``status`` (``optimal``,
        ``gap_reached`` (the user's ``mip_gap``), ``time_limit`` or ``not_proven`` (the proof
        model exceeds ``milp_max_binaries``)), ``gap`` (relative, against ``lower_bound_s``),
        ``objective_s`` and ``lower_bound_s`` (total ground delay [s]), ``heuristic_s``
        (the heuristic plan's total), ``binaries`` (largest model solved), ``solve_time_s``.
    """
    heuristic = heuristic_releases(problem)
    s = _Search(problem, options, heuristic, single_resource_lower_bound(problem))
    s.heuristic = heuristic
    proven = proven_ranges(problem, heuristic)
    _local_search(s, proven)
    # With spacing, the LP of a local model is slow (its packing rows are many and
    # degenerate) and prices only the window rows: the Lagrangian bound is left out.
    priced = problem.min_spacing_s == 0 and not s.closed() and s.left_s() > 0
    prices = _lagrangian_lower(s, proven) if priced else None
    continuous_lower = min(s.lower, s.upper)
    if not s.closed() and s.left_s() > 0:
        _prove(s, prices)
    if s.left_s() <= 0:
        s.timed_out = True
    s.lower = min(s.lower, s.upper)
    gap = 0.0 if s.proven() else (s.upper - s.lower) / s.upper
    if s.proven():
        status = "optimal"
    elif s.closed():
        status = "gap_reached"
    else:
        status = "time_limit" if s.timed_out else "not_proven"
    info: dict[str, float | str] = {
        "status": status,
        "gap": gap,
        "objective_s": s.upper,
        "lower_bound_s": s.lower,
        "heuristic_s": problem.total_delay_s(heuristic),
        "binaries": float(s.binaries),
        "solve_time_s": time.perf_counter() - s.start,
    }
    if problem.min_spacing_s > 0:
        info["grid_s"] = SPACING_GRID_S
        info["continuous_lower_bound_s"] = continuous_lower
    log.info(
        "MILP %s: total delay %.1f s, gap %.3g, %d binaries, %.2f s",
        status,
        s.upper,
        gap,
        s.binaries,
        info["solve_time_s"],
    )
    return s.incumbent, info

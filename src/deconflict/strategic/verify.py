"""The one check every DCB plan passes before a planner returns it.

A plan that puts more flights in a window than the resource allows, releases a
flight before its schedule or breaks the departure separation is an error
(:class:`PlanError`), never a warning: nothing downstream sees it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deconflict.strategic.problem import DCBProblem

RELEASE_TOLERANCE_S = 1e-6
"""Slack allowed on R ≥ S and on Δ for float round-off [s]."""


class PlanError(RuntimeError):
    """A plan broke capacity, departure separation or R ≥ S (a solver or planner fault)."""


@dataclass(frozen=True)
class Occupancy:
    """Flights per window at one resource."""

    resource_id: str
    """Waypoint name."""
    capacity: int
    """Flights allowed per window."""
    first_window: int
    """Index k of ``counts[0]``."""
    counts: np.ndarray
    """Flights in windows first_window, first_window + 1, ..., shape (m,) [int]."""

    @property
    def peak(self) -> int:
        """Most flights in any window."""
        return int(self.counts.max()) if self.counts.size else 0


def occupancy(problem: DCBProblem, release_s: np.ndarray) -> list[Occupancy]:
    """Flights per window at every constrained resource for releases ``release_s`` [s]."""
    windows = problem.windows(np.asarray(release_s, dtype=float))
    out = []
    for j, rid in enumerate(problem.resource_ids):
        k = windows[problem.passes[:, j], j]
        first = int(k.min()) if k.size else 0
        counts = np.bincount(k - first) if k.size else np.zeros(0, dtype=np.int64)
        out.append(Occupancy(rid, int(problem.capacity[j]), first, counts))
    return out


def plan_violations(problem: DCBProblem, release_s: np.ndarray, limit: int = 5) -> list[str]:
    """Every way ``release_s`` breaks the DCB rules, as sentences (at most ``limit`` per kind)."""
    release = np.asarray(release_s, dtype=float)
    if release.shape != problem.scheduled_s.shape:
        return [f"plan has {release.size} release times for {len(problem)} flights"]
    if not np.all(np.isfinite(release)):
        return [f"{int(np.sum(~np.isfinite(release)))} release times are not finite"]
    out: list[str] = []
    early = np.flatnonzero(release < problem.scheduled_s - RELEASE_TOLERANCE_S)
    out += [
        f"flight {problem.flight_id[f]} released at {release[f]:.3f} s before its schedule "
        f"{problem.scheduled_s[f]:.3f} s"
        for f in early[:limit]
    ]
    gaps: list[str] = []
    for seq in problem.sequences:
        order = seq[np.argsort(release[seq], kind="stable")]
        gap = np.diff(release[order])
        for k in np.flatnonzero(gap < problem.separation_s - RELEASE_TOLERANCE_S):
            gaps.append(
                f"flights {problem.flight_id[order[k]]} and {problem.flight_id[order[k + 1]]} "
                f"leave their origin {gap[k]:.3f} s apart (Δ = {problem.separation_s:g} s)"
            )
    out += gaps[:limit]
    close: list[str] = []
    if problem.min_spacing_s > 0:
        for j, rid in enumerate(problem.resource_ids):
            on = np.flatnonzero(problem.passes[:, j])
            times = release[on] + problem.eta_s[on, j]
            order = np.argsort(times, kind="stable")
            gap = np.diff(times[order])
            for k in np.flatnonzero(gap < problem.min_spacing_s - RELEASE_TOLERANCE_S):
                a, b = on[order[k]], on[order[k + 1]]
                close.append(
                    f"flights {problem.flight_id[a]} and {problem.flight_id[b]} pass {rid} "
                    f"{gap[k]:.3f} s apart (spacing {problem.min_spacing_s:g} s)"
                )
    out += close[:limit]
    over = [
        f"resource {occ.resource_id}: {int(c)} flights in window {occ.first_window + k} "
        f"(capacity {occ.capacity})"
        for occ in occupancy(problem, release)
        for k, c in enumerate(occ.counts)
        if c > occ.capacity
    ]
    return out + over[:limit]


def verify_plan(problem: DCBProblem, release_s: np.ndarray, method: str) -> None:
    """Raise :class:`PlanError` unless ``release_s`` keeps capacity, spacing, Δ and R ≥ S.

    Args:
        problem: the DCB instance.
        release_s: release time per flight, shape (n,) [s].
        method: planner name, for the message.
    """
    problems = plan_violations(problem, release_s)
    if problems:
        raise PlanError(
            f"the {method} planner produced an invalid plan and it was discarded: "
            + "; ".join(problems)
        )

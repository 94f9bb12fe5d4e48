"""A thin layer over HiGHS (``highspy``): pass a model as arrays, solve quietly, read the result."""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import highspy
import numpy as np
from scipy import sparse

_STATUS = {
    highspy.HighsModelStatus.kOptimal: "optimal",
    highspy.HighsModelStatus.kTimeLimit: "time_limit",
    highspy.HighsModelStatus.kInfeasible: "infeasible",
    highspy.HighsModelStatus.kInterrupt: "interrupted",
    highspy.HighsModelStatus.kObjectiveTarget: "target_reached",
    highspy.HighsModelStatus.kSolutionLimit: "node_limit",
}


@dataclass(frozen=True)
class MilpModel:
    """A minimisation MILP in column-wise arrays."""

    cost: np.ndarray
    """Objective coefficient per column."""
    col_lower: np.ndarray
    """Column lower bounds."""
    col_upper: np.ndarray
    """Column upper bounds."""
    integer: np.ndarray
    """Column is integer [bool]."""
    matrix: sparse.csc_matrix
    """Constraint matrix, shape (rows, columns)."""
    row_lower: np.ndarray
    """Row lower bounds."""
    row_upper: np.ndarray
    """Row upper bounds."""
    offset: float = 0.0
    """Constant added to the objective."""

    @classmethod
    def from_rows(
        cls,
        cost: Sequence[float],
        col_lower: Sequence[float],
        col_upper: Sequence[float],
        integer: Sequence[bool],
        rows: Sequence[tuple[dict[int, float], float, float]],
        offset: float = 0.0,
    ) -> MilpModel:
        """Build from rows given as ({column: coefficient}, lower, upper)."""
        r_idx = [r for r, (coefs, _, _) in enumerate(rows) for _ in coefs]
        c_idx = [c for coefs, _, _ in rows for c in coefs]
        vals = [v for coefs, _, _ in rows for v in coefs.values()]
        matrix = sparse.csc_matrix(
            (vals, (r_idx, c_idx)), shape=(len(rows), len(cost)), dtype=float
        )
        return cls(
            np.asarray(cost, dtype=float),
            np.asarray(col_lower, dtype=float),
            np.asarray(col_upper, dtype=float),
            np.asarray(integer, dtype=bool),
            matrix,
            np.array([lo for _, lo, _ in rows], dtype=float),
            np.array([hi for _, _, hi in rows], dtype=float),
            offset,
        )


@dataclass(frozen=True)
class HighsResult:
    """Outcome of one solve."""

    status: str
    """``optimal``, ``time_limit``, ``infeasible``, ... (HiGHS model status in words)."""
    x: np.ndarray | None
    """Best solution found (column values), or None."""
    objective: float
    """Its objective (offset included); inf when none."""
    bound: float
    """Proven lower bound on the objective (offset included); -inf when none."""
    time_s: float
    """HiGHS run time [s]."""
    row_dual: np.ndarray | None = None
    """Row duals of an LP solve (``relax=True``), else None."""
    nodes: int = 0
    """Branch-and-bound nodes of a MIP solve."""


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    # highspy prints a banner from C++ when the first Highs object is made, before any option
    # can switch output off; keep it off stdout (which may be carrying JSON).
    sys.stdout.flush()
    try:
        saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    except OSError:  # no usable file descriptor 1: nothing to protect
        yield
        return
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _inf(a: np.ndarray) -> np.ndarray:
    return np.clip(a, -highspy.kHighsInf, highspy.kHighsInf)


def solve_model(
    model: MilpModel,
    start: np.ndarray | None = None,
    *,
    time_limit_s: float | None = None,
    mip_gap: float = 0.0,
    relax: bool = False,
    target: float = -math.inf,
    presolve: bool = False,
    node_limit: int | None = None,
) -> HighsResult:
    """Minimise ``model`` with HiGHS on one thread, from an optional feasible ``start``.

    With ``relax``, solve the LP relaxation and also return its row duals. The search stops
    as soon as a solution reaches ``target`` (a known lower bound: nothing can beat it).
    ``node_limit`` caps the branch-and-bound nodes: unlike a time limit, where it stops does not
    depend on how fast or how busy the machine is.
    """
    with _quiet_stdout():
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    # The MIP search is serial; parallelism belongs to the episodes, not inside one plan.
    h.setOptionValue("threads", 1)
    h.setOptionValue("mip_rel_gap", float(mip_gap))
    h.setOptionValue("mip_abs_gap", 1e-6)
    h.setOptionValue("presolve", "on" if presolve else "off")
    if time_limit_s is not None:
        h.setOptionValue("time_limit", float(time_limit_s))
    if math.isfinite(target):
        h.setOptionValue("objective_target", float(target))
    if node_limit is not None:
        h.setOptionValue("mip_max_nodes", int(node_limit))
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = model.matrix.shape[1], model.matrix.shape[0]
    lp.col_cost_, lp.offset_ = model.cost, model.offset
    lp.col_lower_, lp.col_upper_ = _inf(model.col_lower), _inf(model.col_upper)
    lp.row_lower_, lp.row_upper_ = _inf(model.row_lower), _inf(model.row_upper)
    a = model.matrix
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = a.indptr, a.indices, a.data
    lp.integrality_ = [
        highspy.HighsVarType.kInteger if i and not relax else highspy.HighsVarType.kContinuous
        for i in model.integer
    ]
    h.passModel(lp)
    if start is not None:
        sol = highspy.HighsSolution()
        sol.col_value = list(start)
        sol.value_valid = True
        h.setSolution(sol)
    h.run()
    status = _STATUS.get(h.getModelStatus(), h.modelStatusToString(h.getModelStatus()))
    info = h.getInfo()
    if relax:
        ok = status == "optimal"
        sol = h.getSolution()
        value = float(info.objective_function_value) if ok else math.inf
        return HighsResult(
            status,
            np.array(sol.col_value) if ok else None,
            value,
            value if ok else -math.inf,
            float(h.getRunTime()),
            np.array(sol.row_dual) if ok else None,
        )
    has_x = info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible
    x = np.array(h.getSolution().col_value) if has_x else None
    if x is not None and start is not None:
        # With presolve on, a MIP solved from a given start can report the optimum's objective
        # while getSolution() still returns the start (seen with highspy 1.x): solve again
        # without the start rather than hand back a solution that is not the one reported.
        value = float(model.cost @ x) + model.offset
        if abs(value - info.objective_function_value) > 1e-6 * max(1.0, abs(value)):
            return solve_model(
                model,
                None,
                time_limit_s=time_limit_s,
                mip_gap=mip_gap,
                target=target,
                presolve=presolve,
                node_limit=node_limit,
            )
    bound = float(info.mip_dual_bound) if math.isfinite(info.mip_dual_bound) else -math.inf
    return HighsResult(
        status=status,
        x=x,
        objective=float(info.objective_function_value) if has_x else math.inf,
        bound=bound,
        time_s=float(h.getRunTime()),
        nodes=int(info.mip_node_count),
    )

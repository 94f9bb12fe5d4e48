"""Did a training run collapse? Read off its selection evaluations (``log.csv``).

The test of issue 15 ("no collapse"): after the update where the selection NMAC/fh reached
its best (lowest) value, it never exceeds twice that value. A best of 0 makes any later NMAC a
breach, however small, so the summary also gives the largest later value itself and the
resolution of one evaluation: the NMAC/fh that a single NMAC pair-step on the selection
tables stands for (which the log gives as the smallest non-zero value seen, if any).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

COLUMN = "eval_nmac_per_fh"
"""The selection evaluations' NMAC/fh (NaN on updates without one)."""


def stability(log: pd.DataFrame) -> dict[str, Any]:
    """The no-collapse summary of a run's ``log.csv``.

    Returns:
        ``evaluations``; ``best_nmac_per_fh`` and ``best_at_update`` (the first update reaching
        it); ``max_after_best`` (largest selection NMAC/fh after it, NaN if none);
        ``ratio_after_best`` (max_after_best / best: inf when best is 0 and a later value is
        not); ``evaluations_after_best`` and ``above_twice_best`` (how many of them exceed
        2 x best); ``collapsed`` (any did); ``smallest_nonzero`` (the finest step seen).
    """
    if COLUMN not in log or "update" not in log:
        raise ValueError(f"not a training log: it has no '{COLUMN}' or 'update' column")
    evals = log.loc[log[COLUMN].notna(), ["update", COLUMN]]
    values = evals[COLUMN].to_numpy(dtype=float)
    updates = evals["update"].to_numpy(dtype=int)
    if values.size == 0:
        return {"evaluations": 0, "collapsed": False}
    k = int(np.argmin(values))
    best = float(values[k])
    later = values[k + 1 :]
    above = int(np.sum(later > 2 * best))
    top = float(later.max()) if later.size else math.nan
    if later.size == 0:
        ratio = math.nan
    elif best > 0:
        ratio = top / best
    else:
        ratio = 0.0 if top == 0 else math.inf
    nonzero = values[values > 0]
    return {
        "evaluations": int(values.size),
        "best_nmac_per_fh": best,
        "best_at_update": int(updates[k]),
        "max_after_best": top,
        "ratio_after_best": ratio,
        "evaluations_after_best": int(later.size),
        "above_twice_best": above,
        "collapsed": above > 0,
        "smallest_nonzero": float(nonzero.min()) if nonzero.size else math.nan,
    }

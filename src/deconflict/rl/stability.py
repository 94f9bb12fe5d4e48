"""Did a training run collapse? Read off its selection evaluations (``log.csv``).

The test of issue 15 ("no collapse"): after the update where the selection NMAC/fh reached
its best (lowest) value, it never exceeds twice that value. A best of 0 makes any later NMAC a
breach, however small, so the summary also gives the largest later value itself and the
resolution of one evaluation: the NMAC/fh that a single NMAC pair-step on the selection
tables stands for (which the log gives as the smallest non-zero value seen, if any).

The rule reads noisy numbers. On the 54 selection tables of the mixture runs, one fixed
policy's NMAC/fh moves by a factor of 1.9-9.7 between fresh table sets
(``docs/data/recorded/wide-mixture/PREREGISTERED-noise.md``), so a break on one run's selection
tables is not by itself a change of the policy; flying the kept updates
(``--keep-evaluated``) on more tables tells the two apart.

The collapse these runs show is the *queue episode*: over a few updates most sampled actions
become slow-downs, aircraft queue at 10 kt and the training NMACs multiply. :func:`queue_episode`
reads it off the training rows (``action_slow``, ``nmac_per_episode``). Over ten seeds of the
shipped command, those with 9 or more queued updates ended with no-DCB risk ratios above 0.2 and
the others at or below it. A run with no queue episode can still end unsafe, though: one seed
trained with reward scaling never queued and ended at 0.37.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

COLUMN = "eval_nmac_per_fh"
"""The selection evaluations' NMAC/fh (NaN on updates without one)."""

QUEUE_SHARE = 0.5
"""A training update *queues* when more than this share of its sampled actions slow down (an
untrained policy samples each of the three actions a third of the time)."""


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
        return {"evaluations": 0, "collapsed": False, **queue_episode(log)}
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
        **queue_episode(log),
    }


def queue_episode(log: pd.DataFrame) -> dict[str, Any]:
    """The queue episode of a run's training rows (nothing for a log without action shares).

    Returns:
        ``peak_slow_share`` (largest share of slow-down actions of an update) and
        ``peak_slow_at_update``; ``queue_updates`` (updates above :data:`QUEUE_SHARE`);
        ``peak_train_nmac_per_episode`` (largest training NMAC pair-steps per episode).
    """
    if "action_slow" not in log or "nmac_per_episode" not in log or log.empty:
        return {}
    slow = log["action_slow"].to_numpy(dtype=float)
    k = int(np.nanargmax(slow))
    return {
        "peak_slow_share": float(slow[k]),
        "peak_slow_at_update": int(log["update"].iloc[k]),
        "queue_updates": int(np.sum(slow > QUEUE_SHARE)),
        "peak_train_nmac_per_episode": float(log["nmac_per_episode"].max()),
    }

"""The no-collapse summary of a training log, on hand-built logs."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from deconflict.rl.stability import stability


def _log(evals: list[float | None]) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "update": np.arange(len(evals)),
            "eval_nmac_per_fh": [np.nan if v is None else v for v in evals],
        }
    )


def test_a_later_value_above_twice_the_best_is_a_collapse():
    got = stability(_log([5.0, None, 2.0, 3.0, None, 1.0, 1.5, 2.5, None]))
    assert got["evaluations"] == 6
    assert (got["best_nmac_per_fh"], got["best_at_update"]) == (1.0, 5)
    assert got["evaluations_after_best"] == 2
    assert got["max_after_best"] == 2.5 and got["ratio_after_best"] == 2.5
    assert got["above_twice_best"] == 1 and got["collapsed"]
    assert got["smallest_nonzero"] == 1.0


def test_values_before_the_best_do_not_count_and_ties_keep_the_first_best():
    got = stability(_log([40.0, 1.0, 2.0, 1.0, 1.9]))
    assert got["best_at_update"] == 1
    assert got["above_twice_best"] == 0 and not got["collapsed"]
    assert got["ratio_after_best"] == pytest.approx(2.0)


def test_a_best_of_zero_makes_any_later_nmac_a_breach():
    got = stability(_log([3.0, 0.0, 0.0, 0.05]))
    assert got["ratio_after_best"] == math.inf and got["collapsed"]
    assert got["max_after_best"] == 0.05
    held = stability(_log([3.0, 0.0, 0.0]))
    assert held["ratio_after_best"] == 0.0 and not held["collapsed"]
    last = stability(_log([3.0, 2.0]))  # the best is the last evaluation: nothing after it
    assert math.isnan(last["ratio_after_best"]) and not last["collapsed"]


def test_a_log_without_evaluations_is_no_collapse_and_a_wrong_table_is_refused():
    assert stability(_log([None, None])) == {"evaluations": 0, "collapsed": False}
    with pytest.raises(ValueError, match="not a training log"):
        stability(pd.DataFrame({"update": [0]}))


def test_the_queue_episode_is_read_off_the_training_rows():
    log = _log([None] * 6).assign(
        action_slow=[0.33, 0.2, 0.55, 0.64, 0.3, 0.15],
        nmac_per_episode=[200.0, 90.0, 600.0, 950.0, 80.0, 1.0],
    )
    got = stability(log)
    assert (got["peak_slow_share"], got["peak_slow_at_update"]) == (0.64, 3)
    assert got["queue_updates"] == 2  # 0.55 and 0.64 are above half
    assert got["peak_train_nmac_per_episode"] == 950.0
    assert "peak_slow_share" not in stability(_log([1.0]))  # an older log without shares
    with_evals = stability(log.assign(eval_nmac_per_fh=[5.0, None, 2.0, None, 3.0, None]))
    assert with_evals["best_nmac_per_fh"] == 2.0 and with_evals["queue_updates"] == 2

"""The noise study of the 20,000-episode runs (``wide-mixture/PREREGISTERED-noise.md``): its
saved summaries are what ``w20k/noise/summary.py`` computes from the saved flights, and the
kept-update reruns are the recorded runs (their 54-table rule equals ``heldout.json``'s)."""

from __future__ import annotations

import json
import runpy
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest

W20K = Path(__file__).resolve().parents[2] / "docs/data/recorded/wide-mixture/w20k"
NOISE = W20K / "noise"


def _summary() -> SimpleNamespace:
    """The study's script as a namespace (it is not a package; ``main`` does not run)."""
    return SimpleNamespace(**runpy.run_path(str(NOISE / "summary.py")))


def _same(computed: pd.DataFrame, saved: Path) -> None:
    pd.testing.assert_frame_equal(
        computed.reset_index(drop=True), pd.read_csv(saved), check_dtype=False, rtol=1e-12
    )


def test_saved_summaries_are_recomputed_from_the_saved_flights() -> None:
    summary = _summary()
    _same(summary.spread(NOISE / "spread.csv"), NOISE / "spread-summary.csv")
    curves = sorted(NOISE.glob("curve-s[0-9].csv"))
    assert curves, "no saved curves"
    _same(summary.curves(curves), NOISE / "curves-summary.csv")
    _same(summary.recheck(sorted(NOISE.glob("recheck-s[0-9].csv"))), NOISE / "recheck-summary.csv")


def test_each_kept_run_has_the_recorded_runs_selection_curve() -> None:
    rows = pd.read_csv(NOISE / "curves-summary.csv")
    for row in rows.itertuples():
        recorded = json.loads((W20K / f"seed-{row.seed}" / "heldout.json").read_text())
        s = recorded["stability"]
        assert row.evaluations == s["evaluations"]
        assert row.sel54_best_nmac_per_fh == pytest.approx(s["best_nmac_per_fh"], rel=1e-12)
        assert row.sel54_best_at_update == s["best_at_update"]
        assert row.sel54_ratio_after_best == pytest.approx(s["ratio_after_best"], rel=1e-12)


def test_a_270_table_break_is_rechecked_and_a_kept_rule_is_not() -> None:
    curves = pd.read_csv(NOISE / "curves-summary.csv").set_index("seed")
    checked = pd.read_csv(NOISE / "recheck-summary.csv").set_index("seed")
    assert set(checked.index) == set(curves.index[~curves["fresh270_keeps_rule"]])
    for seed, row in checked.iterrows():
        assert row["best_update"] == curves.loc[seed, "fresh270_best_at_update"]
        assert row["later_update"] == curves.loc[seed, "fresh270_max_after_at_update"]
        assert row["tables"] == 1080
        assert row["recorded_as"] == ("noise" if row["later_over_best"] <= 2 else "policy change")

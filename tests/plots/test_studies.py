"""Study figures draw the published values they are given, and only those (issue 5: plots take
the paper's values as data instead of importing experiments)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.container import ErrorbarContainer
from matplotlib.figure import Figure

from deconflict.plots.studies import comparison_figure, plot_capacity_sweep, published_values

COLUMN = "mac_est_per_100k_fh"


def _sweep() -> pd.DataFrame:
    rows = [
        {"tactical": t, "capacity": c, COLUMN: float(c), f"{COLUMN}_ci95": 0.1}
        for t in ("rule", "other")
        for c in (1, 2, 3)
    ]
    return pd.DataFrame(rows)


def _lines(ax) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    return {
        str(line.get_label()): (np.asarray(line.get_xdata()), np.asarray(line.get_ydata()))
        for line in ax.get_lines()
    }


def test_capacity_sweep_draws_the_given_published_sweep_at_c_1_to_n():
    ax = Figure().subplots()
    plot_capacity_sweep(_sweep(), ax, tls=1.0, paper={"rule": (0.0, 0.5, 4.0, 8.0)})
    lines = _lines(ax)
    x, y = lines["rule-based (paper)"]
    np.testing.assert_array_equal(x, [1, 2, 3, 4])
    np.testing.assert_array_equal(y, [0.0, 0.5, 4.0, 8.0])
    assert "other (paper)" not in lines  # the published sweep has no such method
    assert {"rule-based (ours)", "other (ours)"} <= set(lines)


def test_capacity_sweep_without_published_values_draws_only_ours():
    ax = Figure().subplots()
    plot_capacity_sweep(_sweep(), ax, tls=1.0)
    assert not [label for label in _lines(ax) if "paper" in label]


def test_published_values_follow_the_tables_level_order():
    paper = {"A": {"lowc_per_fh": (1.0, None)}, "B": {"lowc_per_fh": (3.0, 4.0)}}
    order = ("high", "low")
    np.testing.assert_array_equal(
        published_values(paper, order, ["A", "B", "C"], "lowc_per_fh", "high"), [1.0, 3.0, np.nan]
    )
    np.testing.assert_array_equal(
        published_values(paper, order, ["A", "B"], "lowc_per_fh", "low"), [np.nan, 4.0]
    )
    assert np.isnan(published_values(paper, order, ["A"], "lowc_per_fh", "medium")).all()
    assert np.isnan(published_values(paper, order, ["A"], "ground_delay_s", "high")).all()


def _summary(methods, levels) -> pd.DataFrame:
    metrics = ["lowc_per_fh", COLUMN, "alerts_per_flight", "airborne_delay_s", "ground_delay_s"]
    rows = []
    for m in methods:
        for lvl in levels:
            row = {"method": m, "level": lvl}
            for k in metrics:
                row |= {k: 2.0, f"{k}_ci95": 0.5}
            rows.append(row)
    return pd.DataFrame(rows)


def _ticks(ax) -> list:
    """The published-value ticks of a panel: its lines less the caps of the bars' error bars."""
    bars = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
    caps = {id(cap) for c in bars for cap in c.lines[1]}
    return [line for line in ax.get_lines() if id(line) not in caps]


def test_comparison_ticks_come_from_the_given_table_only():
    methods, levels = ["A", "B"], ["low", "high"]
    paper = {"A": {"lowc_per_fh": (1.0, None)}}
    fig = comparison_figure(
        _summary(methods, levels), methods, levels, paper=paper, paper_levels=("high", "low")
    )
    ticks = [np.asarray(line.get_ydata()) for line in _ticks(fig.axes[0])]
    assert len(ticks) == 2  # one per level, in the order of ``levels``
    np.testing.assert_array_equal(ticks[0], [np.nan, np.nan])  # low: empty cell
    np.testing.assert_array_equal(ticks[1], [1.0, np.nan])  # high
    bare = comparison_figure(_summary(methods, levels), methods, levels)
    assert all(not _ticks(ax) for ax in bare.axes)


def test_comparison_with_a_table_needs_its_level_order():
    methods = ["A"]
    with pytest.raises(ValueError, match="paper_levels"):
        comparison_figure(_summary(methods, ["high"]), methods, ["high"], paper={"A": {}})

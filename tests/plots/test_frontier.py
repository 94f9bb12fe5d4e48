"""The frontier figure's Pareto front and that the figure draws from a table alone."""

from __future__ import annotations

import numpy as np
import pandas as pd

from deconflict.plots.frontier import frontier_figure, pareto_front


def test_pareto_front_keeps_exactly_the_undominated_points_by_delay():
    delay = np.array([3.0, 1.0, 2.0, 4.0, 2.0, 5.0])
    risk = np.array([4.0, 5.0, 3.0, 1.0, 3.5, 1.0])
    # (2, 3.5) is dominated by (2, 3); (3, 4) by (2, 3); (5, 1) by (4, 1)
    assert pareto_front(delay, risk).tolist() == [1, 2, 3]
    brute = [
        i
        for i in range(len(delay))
        if not any(
            delay[j] <= delay[i]
            and risk[j] <= risk[i]
            and (delay[j], risk[j]) != (delay[i], risk[i])
            for j in range(len(delay))
        )
    ]
    assert sorted(pareto_front(delay, risk).tolist()) == brute


def test_frontier_figure_has_a_panel_per_uncertainty_and_a_legend_entry_per_family():
    rows = [
        (u, t, f, d, m)
        for u in ("none", "departures normal(0, 15 s)")
        for t in ("none", "rule")
        for f, d, m in (("window DCB", 200.0, 5.0), ("spacing", 100.0, 0.0), ("new", 50.0, 30.0))
    ]
    table = pd.DataFrame(
        rows,
        columns=[
            "uncertainty",
            "tactical",
            "family",
            "ground_delay_s",
            "mac_est_per_100k_fh_default",
        ],
    )
    fig = frontier_figure(table, 0.94, "test")
    assert len(fig.axes) == 2
    labels = fig.legends[0].get_texts()
    assert {"window DCB", "spacing", "new", "TLS 0.94"} <= {t.get_text() for t in labels}

"""Figure 4: demand per window before and after DCB."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from deconflict.plots.dcb import plot_dcb_demand


def test_bars_count_flights_per_window_before_and_after():
    plan = pd.DataFrame(
        {
            "scheduled_departure_s": [0.0, 10.0, 20.0],
            "release_s": [0.0, 200.0, 400.0],
            "eta_X_s": [50.0, 50.0, np.nan],
        }
    )
    fig, ax = plt.subplots()
    plot_dcb_demand(plan, ax, resource="X", window_s=200.0, capacity=1)
    heights = [p.get_height() for p in ax.patches]
    assert heights == [2, 0, 1, 1]  # before: window 0 holds both; after: one each
    assert any(line.get_ydata()[0] == 1 for line in ax.lines)  # the capacity line
    plt.close(fig)

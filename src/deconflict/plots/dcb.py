"""The paper's Figure 4: demand per window at one resource before and after DCB."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from deconflict.strategic.problem import window_index

BEFORE_COLOR = "C0"
AFTER_COLOR = "C1"


def plot_dcb_demand(
    plan: pd.DataFrame,
    ax: Axes,
    *,
    resource: str,
    window_s: float,
    capacity: int | None,
) -> Axes:
    """Bars of flights per window at ``resource`` (scheduled vs planned), capacity, departures.

    Args:
        plan: one row per flight with ``scheduled_departure_s``, ``release_s`` and
            ``eta_<resource>_s`` (a ``plan.csv`` table) [s].
        ax: where to draw.
        resource: waypoint name of the resource.
        window_s: DCB window length W [s].
        capacity: flights allowed per window (None: no line).
    """
    eta = plan[f"eta_{resource}_s"].to_numpy(dtype=float)
    on = ~np.isnan(eta)
    scheduled = plan["scheduled_departure_s"].to_numpy(dtype=float)[on]
    release = plan["release_s"].to_numpy(dtype=float)[on]
    before = window_index(scheduled + eta[on], window_s)
    after = window_index(release + eta[on], window_s)
    top = int(max(before.max(initial=0), after.max(initial=0))) + 1
    k = np.arange(top)
    half = 0.4 * window_s
    ax.bar(
        k * window_s + 0.3 * window_s,
        np.bincount(before, minlength=top),
        width=half,
        color=BEFORE_COLOR,
        label="original demand",
    )
    ax.bar(
        k * window_s + 0.7 * window_s,
        np.bincount(after, minlength=top),
        width=half,
        color=AFTER_COLOR,
        label="after DCB",
    )
    if capacity is not None:
        ax.axhline(capacity, color="crimson", ls="--", lw=1.2, label=f"capacity C = {capacity}")
    ax.plot(
        scheduled,
        np.full(scheduled.size, -0.4),
        "o",
        ms=3.5,
        color=BEFORE_COLOR,
        label="scheduled departures",
    )
    ax.plot(
        release,
        np.full(release.size, -0.9),
        "o",
        ms=3.5,
        color=AFTER_COLOR,
        label="planned departures",
    )
    ax.set_xlim(0, top * window_s)
    ax.set_ylim(bottom=-1.4)
    ax.set_xlabel(f"time [s] (windows of {window_s:g} s by arrival at {resource})")
    ax.set_ylabel("flights per window")
    ax.set_title(f"Traffic demand at {resource}")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    return ax


def dcb_figure(plan: pd.DataFrame, capacities: dict[str, int | None], window_s: float) -> Figure:
    """One :func:`plot_dcb_demand` panel per resource that some flight of ``plan`` passes."""
    names = [r for r in capacities if plan[f"eta_{r}_s"].notna().any()]
    fig = Figure(figsize=(9, 3.6 * len(names)), layout="tight")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(names), 1, squeeze=False)[:, 0]
    for ax, rid in zip(axes, names, strict=True):
        plot_dcb_demand(plan, ax, resource=rid, window_s=window_s, capacity=capacities[rid])
    return fig

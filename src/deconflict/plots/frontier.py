"""The strategic frontier: mean ground delay against estimated MACs, with the TLS line.

Data only: one row per point (planner × tactical method × uncertainty) with its family,
tactical method, ground delay and estimated MACs; the caller passes the TLS.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from deconflict.plots.studies import TACTICAL_STYLE

FAMILY_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">")
"""Markers given to the planner families in order of appearance."""
LINEAR_BELOW = 0.1
"""Estimated MACs below which the y axis is linear (so points with no NMAC show at 0)."""


def pareto_front(delay: np.ndarray, risk: np.ndarray) -> np.ndarray:
    """Indices of the points no other point dominates (less or equal delay and risk, one of
    them strictly less), by increasing delay.

    Args:
        delay: (n,) ground delay of each point [s].
        risk: (n,) estimated MACs of each point.
    """
    order = np.lexsort((risk, delay))
    front: list[int] = []
    best = np.inf
    for i in order:
        if risk[i] < best:
            front.append(int(i))
            best = risk[i]
    return np.asarray(front, dtype=int)


def plot_frontier(
    points: pd.DataFrame,
    ax: Axes,
    tls: float,
    markers: dict[str, str],
    x: str = "ground_delay_s",
    y: str = "mac_est_per_100k_fh_default",
) -> Axes:
    """One marker per point (shape: family, colour: tactical method), the Pareto front of each
    tactical method as a step line, and the TLS as a dashed line."""
    for tactical, group in points.groupby("tactical", sort=False):
        label, color = TACTICAL_STYLE.get(str(tactical), (str(tactical), None))
        for family, rows in group.groupby("family", sort=False):
            ax.scatter(rows[x], rows[y], marker=markers[str(family)], color=color, s=28, alpha=0.8)
        dx, dy = group[x].to_numpy(dtype=float), group[y].to_numpy(dtype=float)
        front = pareto_front(dx, dy)
        # carried on to the largest delay, so that a front of one point still shows
        fx, fy = np.append(dx[front], dx.max()), np.append(dy[front], dy[front][-1])
        ax.step(fx, fy, where="post", color=color, lw=1.2, label=label)
    ax.axhline(tls, color="k", ls="--", lw=1, label=f"TLS {tls:g}")
    ax.set_yscale("symlog", linthresh=LINEAR_BELOW)
    ax.set_xlabel("mean ground delay per flight (s)")
    ax.set_ylabel("estimated MACs / 100,000 fh")
    ax.grid(True, which="both", alpha=0.3)
    return ax


def frontier_figure(points: pd.DataFrame, tls: float, title: str) -> Figure:
    """One panel per uncertainty setting of one demand level; one legend for tactical
    methods (colour) and planner families (marker)."""
    families = list(dict.fromkeys(points["family"].astype(str)))
    markers = {f: FAMILY_MARKERS[k % len(FAMILY_MARKERS)] for k, f in enumerate(families)}
    settings = list(dict.fromkeys(points["uncertainty"].astype(str)))
    fig = Figure(figsize=(5.5 * len(settings), 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(settings), squeeze=False, sharey=True)[0]
    for ax, setting in zip(axes, settings, strict=True):
        plot_frontier(points[points["uncertainty"] == setting], ax, tls, markers)
        ax.set_title("no ETA uncertainty" if setting == "none" else setting, fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    for family, marker in markers.items():
        handles.append(
            axes[0].scatter([], [], marker=marker, color="0.4", s=28)  # legend entry only
        )
        labels.append(family)
    fig.legend(handles, labels, loc="outside right upper", fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig

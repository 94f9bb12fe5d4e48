"""Figures of the studies: capacity sweep against the TLS, and the method comparison.

The published values drawn beside ours come in as data (the callers pass
:mod:`deconflict.experiments.paper`'s tables): plots sit below experiments and never
import them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

PublishedSweep = Mapping[str, Sequence[float]]
"""A published capacity sweep: est. MAC / 1e5 fh at C = 1, 2, ..., by tactical method."""
PublishedTable = Mapping[str, Mapping[str, Sequence[float | None]]]
"""A published comparison table: method -> metric -> one value per demand level, in the
table's own level order (None: the cell is empty)."""

TACTICAL_STYLE = {
    "none": ("no tactical", "C7"),
    "rule": ("rule-based", "C0"),
    "marl": ("MARL", "C3"),
}
"""Legend label and colour of each tactical method."""


def plot_capacity_sweep(
    sweep: pd.DataFrame,
    ax: Axes,
    tls: float,
    column: str = "mac_est_per_100k_fh",
    paper: PublishedSweep | None = None,
) -> Axes:
    """Estimated MACs per 1e5 fh against capacity, one line per tactical method, 95 % CI band,
    the TLS line and (dashed) the paper's sweep.

    Args:
        sweep: one row per (tactical, capacity) with ``column`` and ``column_ci95``.
        ax: where to draw (log scale with a linear part around 0, so zeros show).
        tls: target level of safety [est. MAC / 1e5 fh].
        column: the metric to draw.
        paper: published values to draw (dashed) for the methods it has; None draws none.
    """
    for tactical, group in sweep.groupby("tactical", sort=False):
        group = group.sort_values("capacity")
        label, color = TACTICAL_STYLE.get(str(tactical), (str(tactical), None))
        c = group["capacity"].to_numpy(dtype=float)
        y = group[column].to_numpy(dtype=float)
        half = np.nan_to_num(group[f"{column}_ci95"].to_numpy(dtype=float))
        ax.plot(c, y, "o-", color=color, label=f"{label} (ours)")
        ax.fill_between(c, np.maximum(y - half, 0.0), y + half, color=color, alpha=0.15, lw=0)
        if paper is not None and str(tactical) in paper:
            ref = np.asarray(paper[str(tactical)], dtype=float)
            caps = np.arange(1, ref.size + 1)
            ax.plot(caps, ref, "s--", color=color, alpha=0.6, ms=4, label=f"{label} (paper)")
    ax.axhline(tls, color="k", ls="-.", lw=1.5, label=f"TLS {tls:g}")
    ax.set_yscale("symlog", linthresh=0.1)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("DCB capacity C [flights per 200 s window]")
    ax.set_ylabel("estimated MACs per 100,000 fh")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8, ncol=2)
    return ax


def capacity_sweep_figure(
    sweep: pd.DataFrame, tls: float, title: str = "", paper: PublishedSweep | None = None
) -> Figure:
    """The capacity-sweep figure (the paper's capacity study) with the TLS line and, if given,
    the ``paper``'s sweep."""
    fig = Figure(figsize=(8, 5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    plot_capacity_sweep(sweep, ax, tls, paper=paper)
    if title:
        ax.set_title(title, fontsize=10)
    return fig


COMPARISON_PANELS = (
    ("lowc_per_fh", "LoWC / fh", False),
    ("mac_est_per_100k_fh", "est. MAC / 1e5 fh", True),
    ("alerts_per_flight", "alerts per flight", False),
    ("airborne_delay_s", "airborne delay [s]", False),
    ("ground_delay_s", "ground delay [s]", True),
)
"""Panels of the comparison figure: metric, axis label, log scale."""


def published_values(
    paper: PublishedTable,
    paper_levels: Sequence[str],
    methods: Sequence[str],
    metric: str,
    level: str,
) -> np.ndarray:
    """The published ``metric`` at demand ``level`` for each of ``methods``, NaN where the table
    has no value, shape (len(methods),)."""
    if level not in paper_levels:
        return np.full(len(methods), np.nan)
    i = list(paper_levels).index(level)
    values = [paper.get(m, {}).get(metric) for m in methods]
    return np.array([np.nan if v is None or v[i] is None else v[i] for v in values], dtype=float)


def comparison_figure(
    summary: pd.DataFrame,
    methods: Sequence[str],
    levels: Sequence[str],
    paper: PublishedTable | None = None,
    paper_levels: Sequence[str] = (),
) -> Figure:
    """Grouped bars per metric: methods along x, one bar per demand level, 95 % CI whiskers,
    and, if given, the ``paper``'s value as a black tick on each bar.

    Args:
        summary: one row per (method, level) with each metric and its ``_ci95``.
        methods: methods along x, in order.
        levels: demand levels, one bar each.
        paper: published values by method and metric; None draws no ticks.
        paper_levels: the level order of ``paper``'s values (needed with ``paper``).
    """
    if paper is not None and not paper_levels:
        raise ValueError("comparison_figure: give paper_levels, the level order of paper")
    fig = Figure(figsize=(13, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 3).ravel()
    x = np.arange(len(methods))
    width = 0.8 / max(len(levels), 1)
    for ax, (metric, label, log) in zip(axes, COMPARISON_PANELS, strict=False):
        for j, level in enumerate(levels):
            rows = summary[summary["level"] == level].set_index("method")
            y = np.array([rows[metric].get(m, np.nan) for m in methods], dtype=float)
            err = np.array([rows[f"{metric}_ci95"].get(m, np.nan) for m in methods], dtype=float)
            pos = x - 0.4 + width * (j + 0.5)
            ax.bar(
                pos,
                y,
                width,
                yerr=np.nan_to_num(err),
                capsize=2,
                color=f"C{j}",
                label=f"{level} demand",
            )
            if paper is not None:
                ref_y = published_values(paper, paper_levels, methods, metric, level)
                ax.plot(pos, ref_y, "_", color="k", ms=12, mew=2, label="paper" if j == 0 else None)
        ax.set_xticks(x, methods, rotation=30, ha="right", fontsize=8)
        ax.set_title(label, fontsize=10)
        if log:
            ax.set_yscale("symlog", linthresh=1.0)
            ax.set_ylim(bottom=0.0)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    for ax in axes[len(COMPARISON_PANELS) :]:
        ax.set_visible(False)
    return fig

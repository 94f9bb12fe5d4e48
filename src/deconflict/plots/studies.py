"""Figures of the studies: capacity sweep against the TLS, and the method comparison."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from deconflict.experiments.paper import LEVELS, PAPER_COMPARISON, PAPER_SWEEP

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
    paper: bool = True,
) -> Axes:
    """Estimated MACs per 1e5 fh against capacity, one line per tactical method, 95 % CI band,
    the TLS line and (dashed) the paper's sweep.

    Args:
        sweep: one row per (tactical, capacity) with ``column`` and ``column_ci95``.
        ax: where to draw (log scale with a linear part around 0, so zeros show).
        tls: target level of safety [est. MAC / 1e5 fh].
        column: the metric to draw.
        paper: also draw the paper's values where it has them.
    """
    for tactical, group in sweep.groupby("tactical", sort=False):
        group = group.sort_values("capacity")
        label, color = TACTICAL_STYLE.get(str(tactical), (str(tactical), None))
        c = group["capacity"].to_numpy(dtype=float)
        y = group[column].to_numpy(dtype=float)
        half = np.nan_to_num(group[f"{column}_ci95"].to_numpy(dtype=float))
        ax.plot(c, y, "o-", color=color, label=f"{label} (ours)")
        ax.fill_between(c, np.maximum(y - half, 0.0), y + half, color=color, alpha=0.15, lw=0)
        if paper and str(tactical) in PAPER_SWEEP:
            ref = np.asarray(PAPER_SWEEP[str(tactical)], dtype=float)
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


def capacity_sweep_figure(sweep: pd.DataFrame, tls: float, title: str = "") -> Figure:
    """The capacity-sweep figure (the paper's capacity study) with the TLS line."""
    fig = Figure(figsize=(8, 5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    plot_capacity_sweep(sweep, ax, tls)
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


def comparison_figure(
    summary: pd.DataFrame, methods: Sequence[str], levels: Sequence[str] = LEVELS
) -> Figure:
    """Grouped bars per metric: methods along x, one bar per demand level, 95 % CI whiskers,
    the paper's value as a black tick on each bar."""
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
            ref = [PAPER_COMPARISON.get(m, {}).get(metric) for m in methods]
            ref_y = np.array(
                [
                    r[LEVELS.index(level)]
                    if r and level in LEVELS and r[LEVELS.index(level)] is not None
                    else np.nan
                    for r in ref
                ],
                dtype=float,
            )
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

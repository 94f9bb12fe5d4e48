"""Learning curves (the paper's Figures 6 and 7) from training logs."""

from __future__ import annotations

from typing import Literal

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from deconflict.rl.rewards import REWARD_TERMS

_TERM_LABELS = {
    "safety_nmac": "NMAC penalty",
    "safety_lowc": "LoWC penalty",
    "time_step": "step penalty",
    "time_over": "over-time penalty",
    "time_delay": "delay penalty",
    "action": "speed-change penalty",
}


def _finish(
    ax: Axes, ylabel: str, title: str, legend: Literal["lower right", "upper right"]
) -> Axes:
    """Labels, grid and legend of a panel against training episodes."""
    ax.set_xlabel("training episodes")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc=legend)
    return ax


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average (shorter at the start)."""
    s = pd.Series(values).rolling(window, min_periods=1).mean()
    return s.to_numpy()


def plot_learning_curve(log: pd.DataFrame, ax: Axes, title: str = "", window: int = 10) -> Axes:
    """Total reward per agent and each reward component against training episodes."""
    x = log["episodes"].to_numpy()
    ax.plot(
        x, smooth(log["reward_per_agent"].to_numpy(), window), color="k", lw=2, label="total reward"
    )
    for k, term in enumerate(REWARD_TERMS):
        col = f"reward_{term}"
        if col in log and np.any(log[col].to_numpy() != 0):
            ax.plot(
                x,
                smooth(log[col].to_numpy(), window),
                lw=1.2,
                color=f"C{k}",
                label=_TERM_LABELS[term],
            )
    return _finish(ax, "reward per aircraft", title, "lower right")


def plot_learning_comparison(logs: dict[str, pd.DataFrame], ax: Axes, window: int = 10) -> Axes:
    """Total reward per agent of several runs on one axis (e.g. forward vs all detection)."""
    for k, (name, log) in enumerate(logs.items()):
        ax.plot(
            log["episodes"],
            smooth(log["reward_per_agent"].to_numpy(), window),
            lw=1.8,
            color=f"C{k}",
            label=name,
        )
    return _finish(ax, "reward per aircraft", "total reward", "lower right")


def learning_figure(logs: dict[str, pd.DataFrame], window: int = 10) -> Figure:
    """One :func:`plot_learning_curve` panel per training log, plus all totals together."""
    n = len(logs) + (1 if len(logs) > 1 else 0)
    cols = min(n, 2)
    rows = -(-n // cols)
    fig = Figure(figsize=(6.5 * cols, 4.0 * rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, (name, log) in zip(axes, logs.items(), strict=False):
        plot_learning_curve(log, ax, title=name, window=window)
    if len(logs) > 1:
        plot_learning_comparison(logs, axes[len(logs)], window=window)
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig


def selection_figure(logs: dict[str, pd.DataFrame]) -> Figure:
    """The selection evaluations of each run (NMAC/fh against training episodes, symmetric-log
    axis so that 0 shows): a marker at the best value where it was first reached and a dashed
    line at twice it from there on, the bound of the no-collapse test
    (:func:`deconflict.rl.stability.stability`)."""
    from deconflict.rl.stability import COLUMN, stability

    fig = Figure(figsize=(7.5, 4.2), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    smallest = []
    for k, (name, log) in enumerate(logs.items()):
        if COLUMN not in log:
            continue
        evals = log[log[COLUMN].notna()]
        x, y = evals["episodes"].to_numpy(), evals[COLUMN].to_numpy(dtype=float)
        test = stability(log)
        if not test["evaluations"]:
            continue
        label = f"{name} ({'breaches 2 x best' if test['collapsed'] else 'within 2 x best'})"
        ax.plot(x, y, lw=1.4, color=f"C{k}", label=label)
        at = int(np.flatnonzero(evals["update"].to_numpy() == test["best_at_update"])[0])
        ax.plot([x[at]], [y[at]], "o", color=f"C{k}")
        ax.plot([x[at], x[-1]], [2 * y[at]] * 2, ls="--", lw=1, color=f"C{k}")
        if np.any(y > 0):
            smallest.append(float(y[y > 0].min()))
    ax.set_yscale("symlog", linthresh=min(smallest, default=0.01))
    _finish(
        ax,
        "selection NMAC / flight hour",
        "selection evaluations (dot: best; dashed: twice the best)",
        "upper right",
    )
    return fig

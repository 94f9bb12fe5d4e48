"""Speed curves (the paper's Figure 8): speed [kt] against time for some aircraft of one episode."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from deconflict.errors import InputError
from deconflict.plots.recorded import RecordedEpisode
from deconflict.units import KT_TO_MPS


@dataclass(frozen=True)
class SpeedCurves:
    """Speed traces of a few flights of one episode."""

    t_s: np.ndarray
    """Sample times, (n_t,) [s]."""
    speed_kt: np.ndarray
    """Speeds, (n_t, k) [kt]; NaN while a flight is not airborne."""
    flight_ids: tuple[str, ...]
    """Flight id of each column."""
    title: str
    """Panel title (the run's methods)."""


def spread_indices(n: int, count: int) -> list[int]:
    """``count`` flight slots spread uniformly over ``n`` (the paper drew 8 of 30 this way)."""
    if count < 1:
        raise InputError(f"--aircraft must be >= 1 (got {count})")
    if count >= n:
        return list(range(n))
    return sorted({int(round(x)) for x in np.linspace(0, n - 1, count)})


def choose_flights(
    record: RecordedEpisode, count: int = 8, flight_ids: Sequence[str] | None = None
) -> list[str]:
    """Flight ids to draw: the given ones (checked) or ``count`` spread over the episode."""
    known = record.flight_ids
    if flight_ids:
        missing = [f for f in flight_ids if f not in known]
        if missing:
            raise InputError(
                f"flight '{missing[0]}' is not in episode {record.episode} of "
                f"'{record.run_dir}': its flights are {', '.join(known)}"
            )
        return list(flight_ids)
    return [known[i] for i in spread_indices(len(known), count)]


def speed_curves(record: RecordedEpisode, flight_ids: Sequence[str]) -> SpeedCurves:
    """The speed traces of ``flight_ids`` (each must be in the episode)."""
    slot = {f: k for k, f in enumerate(record.flight_ids)}
    missing = [f for f in flight_ids if f not in slot]
    if missing:
        raise InputError(
            f"flight '{missing[0]}' is not in episode {record.episode} of '{record.run_dir}'"
        )
    cols = [slot[f] for f in flight_ids]
    return SpeedCurves(
        t_s=record.t_s,
        speed_kt=record.speed_mps[:, cols] / KT_TO_MPS,
        flight_ids=tuple(flight_ids),
        title=f"{record.run_dir.name}: {record.label}",
    )


def plot_speed_curves(
    curves: SpeedCurves, ax: Axes, colors: Mapping[str, str] | None = None
) -> Axes:
    """One line per flight: speed [kt] against simulated time [s].

    Args:
        curves: the traces.
        ax: axes to draw on.
        colors: colour per flight id, so the same flight looks the same in every panel;
            None = the default colour cycle.
    """
    for k, fid in enumerate(curves.flight_ids):
        color = colors[fid] if colors and fid in colors else f"C{k % 10}"
        ax.plot(curves.t_s, curves.speed_kt[:, k], "-", lw=1.2, color=color, label=fid)
    ax.set_title(curves.title, fontsize=9)
    ax.set_xlabel("simulation time [s]")
    ax.set_ylabel("speed [kt]")
    ax.grid(True, alpha=0.3)
    return ax


def speed_figure(
    records: Sequence[RecordedEpisode], aircraft: int = 8, flight_ids: Sequence[str] | None = None
) -> tuple[Figure, list[str]]:
    """One panel per recorded run, the same aircraft (and colours) in each, shared axes.

    Raises:
        InputError: a run holds none of the chosen flights (runs of different demand).
    """
    ids = choose_flights(records[0], aircraft, flight_ids)
    colors = {fid: f"C{k % 10}" for k, fid in enumerate(ids)}
    fig = Figure(figsize=(9, 2.8 * len(records) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(records), 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    for record, ax in zip(records, axes, strict=True):
        present = [f for f in ids if f in record.flight_ids]
        if not present:
            raise InputError(
                f"none of the flights {', '.join(ids)} is in episode {record.episode} of "
                f"'{record.run_dir}': compare runs of the same demand"
            )
        plot_speed_curves(speed_curves(record, present), ax, colors)
    for ax in axes[:-1]:
        ax.set_xlabel("")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=8, title="flight")
    return fig, ids

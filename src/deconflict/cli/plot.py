"""``deconflict plot``: figures rebuilt from saved run directories."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from deconflict.cli import app
from deconflict.cli.common import console, output_path
from deconflict.errors import InputError
from deconflict.plots.recorded import load_recorded_episode
from deconflict.plots.speed import choose_flights, plot_speed_curves, speed_curves

plot_app = typer.Typer(help="Figures rebuilt from saved runs.", no_args_is_help=True)
app.add_typer(plot_app, name="plot")


RunsArg = Annotated[
    list[Path], typer.Argument(help="Run directories recorded with --trajectories, one panel each.")
]
AircraftOpt = Annotated[
    int, typer.Option(help="Number of aircraft, spread uniformly over the episode's flights.")
]
FlightsOpt = Annotated[
    str | None, typer.Option(help="Comma-separated flight ids to draw instead (e.g. U003,D007).")
]


@plot_app.command("speed-curves")
def speed_curves_cmd(
    runs: RunsArg,
    aircraft: AircraftOpt = 8,
    flights: FlightsOpt = None,
    episode: Annotated[int, typer.Option(help="Episode of each run.")] = 0,
    out: Annotated[Path, typer.Option(help="Figure file (PNG, PDF, SVG).")] = Path("speed.png"),
) -> None:
    """Speed (kt) against time of the same aircraft in several runs (the paper's Figure 8)."""
    output_path(out, "the figure")
    records = [load_recorded_episode(r, episode) for r in runs]
    wanted = [f.strip() for f in flights.split(",") if f.strip()] if flights else None
    ids = choose_flights(records[0], aircraft, wanted)
    colors = {fid: f"C{k % 10}" for k, fid in enumerate(ids)}
    fig = Figure(figsize=(9, 2.8 * len(records) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(records), 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    for record, ax in zip(records, axes, strict=True):
        present = [f for f in ids if f in record.flight_ids]
        if not present:
            raise InputError(
                f"none of the flights {', '.join(ids)} is in episode {episode} of "
                f"'{record.run_dir}': compare runs of the same demand"
            )
        plot_speed_curves(speed_curves(record, present), ax, colors)
    for ax in axes[:-1]:
        ax.set_xlabel("")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=8, title="flight")
    try:
        fig.savefig(out, dpi=120)
    except ValueError as exc:  # unknown image format
        raise InputError(f"cannot write '{out}': {exc}") from exc
    console.print(f"speed curves of {len(ids)} aircraft, {len(records)} runs, written to {out}")


@plot_app.command("learning-curves")
def learning_curves_cmd(
    runs: Annotated[list[Path], typer.Argument(help="Training run directories (with log.csv).")],
    window: Annotated[int, typer.Option(help="Moving-average window in updates.")] = 10,
    out: Annotated[Path, typer.Option(help="Figure file (PNG, PDF, SVG).")] = Path("lc.png"),
) -> None:
    """Reward per aircraft by component, one panel per run, plus all totals together
    (the paper's Figures 6 and 7)."""
    import pandas as pd

    from deconflict.plots.learning import plot_learning_comparison, plot_learning_curve

    output_path(out, "the figure")
    logs = {}
    for run in runs:
        path = run / "log.csv"
        if not path.exists():
            raise InputError(
                "not a training run (no log.csv): train one with `deconflict train --out DIR`",
                source=str(run),
            )
        logs[run.name] = pd.read_csv(path)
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
    fig.savefig(out, dpi=130)
    console.print(f"learning curves written to {out}")

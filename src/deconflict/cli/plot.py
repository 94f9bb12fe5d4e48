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
            raise InputError(f"none of the flights {', '.join(ids)} is in episode {episode} of "
                             f"'{record.run_dir}': compare runs of the same demand")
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

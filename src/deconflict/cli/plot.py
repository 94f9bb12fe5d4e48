"""``deconflict plot``: figures rebuilt from saved run directories."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from deconflict.checks import Range
from deconflict.cli import app
from deconflict.cli.common import IMAGE_FORMATS, console, output_path, ranged
from deconflict.errors import InputError

plot_app = typer.Typer(help="Figures rebuilt from saved runs.", no_args_is_help=True)
app.add_typer(plot_app, name="plot")


RunsArg = Annotated[
    list[Path], typer.Argument(help="Run directories recorded with --trajectories, one panel each.")
]
AircraftOpt = Annotated[
    int,
    ranged(Range(1, 1000), "Number of aircraft, spread uniformly over the episode's flights."),
]
FlightsOpt = Annotated[
    str | None, typer.Option(help="Comma-separated flight ids to draw instead (e.g. U003,D007).")
]


@plot_app.command("speed-curves")
def speed_curves_cmd(
    runs: RunsArg,
    aircraft: AircraftOpt = 8,
    flights: FlightsOpt = None,
    episode: Annotated[int, ranged(Range(0), "Episode of each run.")] = 0,
    out: Annotated[Path, typer.Option(help="Figure file (PNG, PDF, SVG).")] = Path("speed.png"),
) -> None:
    """Speed (kt) against time of the same aircraft in several runs (the paper's Figure 8)."""
    from deconflict.plots.recorded import load_recorded_episode
    from deconflict.plots.speed import speed_figure

    output_path(out, "the figure", IMAGE_FORMATS)
    records = [load_recorded_episode(r, episode) for r in runs]
    wanted = [f.strip() for f in flights.split(",") if f.strip()] if flights else None
    fig, ids = speed_figure(records, aircraft, wanted)
    try:
        fig.savefig(out, dpi=120)
    except ValueError as exc:  # unknown image format
        raise InputError(f"cannot write '{out}': {exc}") from exc
    console.print(f"speed curves of {len(ids)} aircraft, {len(records)} runs, written to {out}")


@plot_app.command("learning-curves")
def learning_curves_cmd(
    runs: Annotated[list[Path], typer.Argument(help="Training run directories (with log.csv).")],
    window: Annotated[int, ranged(Range(1, 100_000), "Moving-average window in updates.")] = 10,
    out: Annotated[Path, typer.Option(help="Figure file (PNG, PDF, SVG).")] = Path("lc.png"),
    selection: Annotated[
        bool,
        typer.Option(
            "--selection",
            help="Plot the selection evaluations instead (NMAC/fh of each run, its best and "
            "twice the best: the no-collapse test).",
        ),
    ] = False,
) -> None:
    """Reward per aircraft by component, one panel per run, plus all totals together
    (the paper's Figures 6 and 7); --selection: the selection evaluations of every run."""
    import pandas as pd

    from deconflict.plots.learning import learning_figure, selection_figure

    output_path(out, "the figure", IMAGE_FORMATS)
    logs = {}
    for run in runs:
        path = run / "log.csv"
        if not path.exists():
            raise InputError(
                "not a training run (no log.csv): train one with `deconflict train --out DIR`",
                source=str(run),
            )
        logs[run.name] = pd.read_csv(path)
    fig = selection_figure(logs) if selection else learning_figure(logs, window)
    fig.savefig(out, dpi=130)
    console.print(f"learning curves written to {out}")

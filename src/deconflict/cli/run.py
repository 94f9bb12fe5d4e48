"""``deconflict run FILE``: run the experiment a TOML file describes (see
:mod:`deconflict.experiments.experiment`); every ``simulate`` run directory holds one."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from deconflict.cli import app
from deconflict.cli.common import limit_threads


@app.command("run")
def run(
    file: Annotated[Path, typer.Argument(help="Experiment file (experiment.toml).")],
    out: Annotated[
        Path | None, typer.Option(help="Run directory (default runs/simulate/<UTC time>).")
    ] = None,
    json_: Annotated[
        bool, typer.Option("--json", help="Print one JSON object on stdout instead of a table.")
    ] = False,
    overwrite: Annotated[
        bool,
        typer.Option(help="Replace the run in --out (else: resume it, or refuse another one)."),
    ] = False,
) -> None:
    """Run the experiment an experiment.toml describes, exactly as simulate ran it."""
    limit_threads()
    from deconflict.cli.simulate import execute
    from deconflict.experiments.experiment import ExperimentConfig

    execute(ExperimentConfig.from_toml(file), out, json_, overwrite)

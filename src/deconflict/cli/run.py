"""``deconflict run FILE``: run the experiment a TOML file describes (see
:mod:`deconflict.experiments.experiment`); every ``simulate`` run directory holds one."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from deconflict.cli import app
from deconflict.cli.common import JsonOpt, OverwriteOpt, RunOutOpt, limit_threads


@app.command("run")
def run(
    file: Annotated[Path, typer.Argument(help="Experiment file (experiment.toml).")],
    out: RunOutOpt = None,
    json_: JsonOpt = False,
    overwrite: OverwriteOpt = False,
) -> None:
    """Run the experiment an experiment.toml describes, exactly as simulate ran it."""
    limit_threads()
    from deconflict.cli.execute import execute
    from deconflict.experiments.experiment import ExperimentConfig

    execute(ExperimentConfig.from_toml(file), out, json_, overwrite)

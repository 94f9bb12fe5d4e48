"""``deconflict run FILE``: run what a file in a run folder describes. An ``experiment.toml``
(every ``simulate`` run directory holds one, see :mod:`deconflict.experiments.experiment`)
runs that experiment; a ``study.toml`` or ``train.toml`` (the ``experiment``, ``reproduce``
and ``train`` folders hold one, see :mod:`deconflict.cli.command_file`) runs that command
again with the options it recorded."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from deconflict.cli import app
from deconflict.cli.common import JsonOpt, OverwriteOpt, limit_threads
from deconflict.errors import InputError


@app.command("run")
def run(
    file: Annotated[
        Path, typer.Argument(help="experiment.toml, study.toml or train.toml of a run folder.")
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            help="Run folder. Default: a new runs/simulate/<UTC time> for an experiment.toml; "
            "the folder holding the file for a study.toml or train.toml (the run resumes, or "
            "its tables are rewritten from the episodes kept)."
        ),
    ] = None,
    json_: JsonOpt = False,
    overwrite: OverwriteOpt = False,
) -> None:
    """Run a run folder's file again: an experiment.toml as simulate ran it, a study.toml or
    train.toml as the command that wrote it."""
    limit_threads()
    from deconflict.cli.command_file import is_command_file, replay
    from deconflict.cli.execute import execute
    from deconflict.experiments.experiment import ExperimentConfig
    from deconflict.experiments.tomlfile import read_toml

    data = read_toml(file, "run file")
    if is_command_file(data):
        if json_:
            raise InputError(
                "--json prints a simulate summary: it is for an experiment.toml, not a "
                f"{file.name} (leave it out)"
            )
        replay(file, data, out, overwrite)
        return
    execute(ExperimentConfig.from_toml(file), out, json_, overwrite)

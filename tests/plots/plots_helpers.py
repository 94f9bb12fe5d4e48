"""Running the real CLI in-process (typer's CliRunner on the app), for the plot tests."""

from __future__ import annotations

from typer.testing import CliRunner

import deconflict.cli
from deconflict.cli import app

deconflict.cli.register_all()


def invoke(*args: str) -> str:
    """Run ``deconflict ARGS`` on the typer app; fail with its output unless it succeeds."""
    result = CliRunner().invoke(app, list(args))
    assert result.exit_code == 0, (result.output, result.exception)
    return result.output

"""The ``deconflict`` console script."""

from __future__ import annotations

import sys

import typer
from rich.console import Console
from rich.markup import escape

from deconflict.errors import InputError

app = typer.Typer(
    name="deconflict",
    help="Integrated conflict management for Urban Air Mobility: simulate, plan, evaluate.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

_err = Console(stderr=True)


def _register() -> None:
    # Command modules register themselves on import; imported here to keep start-up in one place.
    from deconflict.cli import (  # noqa: F401
        demand,
        experiment,
        plan,
        plot,
        replay,
        reproduce,
        scenario,
        simulate,
        train,
    )


def main() -> None:
    """Entry point: run the app, turning an :class:`InputError` into one paragraph and exit 2.

    Usage errors (unknown option, bad value) are reported by typer itself, also with exit 2.
    """
    _register()
    try:
        app()
    except InputError as exc:
        _err.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
        sys.exit(2)

"""The ``deconflict`` console script.

Start-up is kept to typer and rich: the command table below is static, so ``--help`` lists the
commands without importing them, and a command's module (and what it imports) loads only when
that command runs or shows its own help. Each command module imports the heavy libraries
(numpy, pandas, scipy, numba, torch, matplotlib) inside its function, after argument parsing.
``tests/cli/test_startup.py`` checks both: the table matches the commands, and ``--help`` and
an argument error import none of the heavy libraries.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

import typer
from typer.core import TyperCommand, TyperGroup

from deconflict.errors import InputError

COMMANDS: dict[str, tuple[str, str]] = {
    "demand": (
        "deconflict.cli.demand",
        "Draw one flight schedule table (SPEC §1) and write it as a demand CSV.",
    ),
    "plan": (
        "deconflict.cli.plan",
        "Plan ground delays for one flight schedule and report delay, gap and window occupancy.",
    ),
    "replay": (
        "deconflict.cli.replay",
        "Animated map of one episode: routes, resources, aircraft coloured by separation state.",
    ),
    "reproduce": (
        "deconflict.cli.reproduce",
        "P(MAC|NMAC), the capacity sweep, the six-method comparison, an ETA sensitivity study, "
        "speed curves, DCB and learning-curve figures, and report.md comparing all with the "
        "paper.",
    ),
    "simulate": (
        "deconflict.cli.simulate",
        "Simulate Monte Carlo episodes; report every safety and efficiency metric (mean, 95 % CI).",
    ),
    "run": (
        "deconflict.cli.run",
        "Run the experiment an experiment.toml describes, exactly as simulate ran it.",
    ),
    "train": (
        "deconflict.cli.train",
        "Train the attention policy with PPO on DCB-conditioned schedule tables.",
    ),
    "experiment": (
        "deconflict.cli.experiment",
        "The paper's studies: P(MAC|NMAC), capacity sweep, comparison, speed curves.",
    ),
    "plot": ("deconflict.cli.plot", "Figures rebuilt from saved runs."),
    "scenario": ("deconflict.cli.scenario", "List, inspect and export route networks."),
}
"""Command name -> (module that registers it on :data:`app`, its one-line help)."""


class LazyGroup(TyperGroup):
    """A typer group whose commands are imported on first use (see the module docstring)."""

    _listing = False

    def list_commands(self, ctx: Any) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: Any, cmd_name: str) -> Any | None:
        if cmd_name in self.commands:
            return self.commands[cmd_name]
        if cmd_name not in COMMANDS:
            return None
        module, short = COMMANDS[cmd_name]
        if self._listing:  # the group's own --help: name and one line, nothing imported
            return TyperCommand(name=cmd_name, help=short)
        importlib.import_module(module)
        built = typer.main.get_group(app)
        command = built.commands.get(cmd_name)
        if command is not None:
            self.commands[cmd_name] = command
        return command

    def resolve_command(
        self, ctx: Any, args: list[str]
    ) -> tuple[str | None, Any | None, list[str]]:
        try:
            return super().resolve_command(ctx, args)
        except Exception as exc:  # typer's UsageError; it suggests only loaded commands
            from difflib import get_close_matches

            message = getattr(exc, "message", None)
            if not isinstance(message, str):
                raise

            matches = get_close_matches(args[0], list(COMMANDS)) if args else []
            if matches and "Did you mean" not in message:
                exc.message = (  # type: ignore[attr-defined]  # typer's vendored UsageError
                    message.rstrip(".")
                    + ". Did you mean "
                    + ", ".join(repr(m) for m in matches)
                    + "?"
                )
            raise

    def format_help(self, ctx: Any, formatter: Any) -> None:
        self._listing = True
        try:
            super().format_help(ctx, formatter)
        finally:
            self._listing = False


app = typer.Typer(
    name="deconflict",
    cls=LazyGroup,
    help="Integrated conflict management for Urban Air Mobility: simulate, plan, evaluate.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root() -> None:
    """Integrated conflict management for Urban Air Mobility: simulate, plan, evaluate."""


def register_all() -> None:
    """Import every command module (for tests and documentation, which need them all)."""
    for module, _ in COMMANDS.values():
        importlib.import_module(module)


def main(argv: Any = None) -> None:
    """Entry point: run the app, turning an :class:`InputError` into one paragraph and exit 2.

    Usage errors (unknown option, bad value) are reported by typer itself, also with exit 2.
    """
    try:
        app(args=argv)
    except InputError as exc:
        from rich.console import Console
        from rich.markup import escape

        Console(stderr=True).print(
            f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True
        )
        sys.exit(2)

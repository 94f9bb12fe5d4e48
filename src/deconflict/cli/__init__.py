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
import os
import sys
from pathlib import Path
from typing import Any

import typer
from typer.core import TyperCommand, TyperGroup

from deconflict.errors import InputError, WorkerDied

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
        "Run a run folder's file again: an experiment.toml as simulate ran it, a study.toml or "
        "train.toml as the command that wrote it.",
    ),
    "train": (
        "deconflict.cli.train",
        "Train the attention policy with PPO on DCB-conditioned schedule tables.",
    ),
    "experiment": (
        "deconflict.cli.experiment",
        "The paper's studies: P(MAC|NMAC), capacity sweep, comparison, speed curves, and the "
        "strategic frontier.",
    ),
    "eta-model": (
        "deconflict.cli.eta",
        "Learn an ETA-uncertainty model from simulated episodes; save it (JSON) and plot it.",
    ),
    "plot": ("deconflict.cli.plot", "Figures rebuilt from saved runs."),
    "scenario": ("deconflict.cli.scenario", "List, inspect, export and build route networks."),
    "bluesky": (
        "deconflict.cli.bluesky",
        "Export to, fly inside and cross-validate against the BlueSky simulator.",
    ),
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


INTERRUPTED_CODE = 130
"""Exit code after Ctrl-C (SIGINT), as shells report 128 + signal 2."""
CRASH_CODE = 1
"""Exit code after an unexpected error (a bug: its traceback is saved, not shown)."""


def main(argv: Any = None) -> None:
    """Entry point: run the app; no traceback ever reaches the user.

    * :class:`InputError` (bad input): one paragraph on stderr, exit 2. Usage errors (unknown
      option, a value of the wrong type) are reported by typer itself, also with exit 2.
    * :class:`WorkerDied` (a worker process was killed): one paragraph, exit 1.
    * Ctrl-C: one line saying the command was interrupted, exit 130.
    * Anything else (a bug): a short message naming the exception and the file its traceback
      was saved to (:func:`save_traceback`), exit 1.
    """
    try:
        app(args=argv)
    except InputError as exc:
        _error(escape_markup(str(exc)))
        sys.exit(2)
    except WorkerDied as exc:  # not a bug: the message says what was lost and what to do
        _error(escape_markup(str(exc)))
        sys.exit(CRASH_CODE)
    except KeyboardInterrupt:
        _interrupted()
    except SystemExit as exc:
        if exc.code == INTERRUPTED_CODE and _from_interrupt(exc):
            _interrupted()
        raise
    except Exception as exc:  # a bug: keep the traceback for the report, show one paragraph
        path = save_traceback(exc)
        where = f"the traceback is saved in {path}" if path else "the traceback could not be saved"
        _error(
            escape_markup(
                f"unexpected internal error ({type(exc).__name__}: {_first_line(exc)}); {where}. "
                "Please report it with that file and the command line."
            )
        )
        sys.exit(CRASH_CODE)


def _from_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` comes from a KeyboardInterrupt (typer turns one into ``Exit(130)``)."""
    seen: BaseException | None = exc
    for _ in range(8):
        if seen is None:
            return False
        if isinstance(seen, KeyboardInterrupt):
            return True
        seen = seen.__cause__ or seen.__context__
    return False


def _interrupted() -> None:
    _error(
        "interrupted (Ctrl-C): the command stopped. Files it had finished writing are kept; "
        "simulate, experiment, reproduce and train resume from them when run again.",
        label="interrupted",
    )
    sys.exit(INTERRUPTED_CODE)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:200] if text else "no message"


def escape_markup(text: str) -> str:
    """``text`` with rich markup escaped (square brackets print as themselves)."""
    from rich.markup import escape

    return escape(text)


def _error(message: str, label: str = "error") -> None:
    from rich.console import Console

    Console(stderr=True).print(f"[bold red]{label}:[/] {message}", highlight=False, soft_wrap=True)


def crash_dir() -> Path:
    """Folder of saved tracebacks: ``$XDG_CACHE_HOME/deconflict/crashes`` (default
    ``~/.cache/deconflict/crashes``)."""
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "deconflict" / "crashes"


def save_traceback(exc: BaseException) -> Path | None:
    """Write the traceback of ``exc`` with the command line to a new, timestamped file in
    :func:`crash_dir` (or the system temp folder if that is not writable); its path, or None
    if neither could be written."""
    import datetime as dt
    import tempfile
    import traceback

    stamp = dt.datetime.now(dt.UTC).strftime("%Y%m%dT%H%M%S.%fZ")
    text = f"command: {' '.join(sys.argv)}\ntime: {stamp}\n\n" + "".join(
        traceback.format_exception(exc)
    )
    for folder in (crash_dir(), Path(tempfile.gettempdir()) / "deconflict-crashes"):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / f"traceback-{stamp}-{os.getpid()}.txt"
            path.write_text(text, encoding="utf-8")
            return path
        except OSError:
            continue
    return None

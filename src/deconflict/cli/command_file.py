"""The file that replays a command: ``study.toml`` of the ``experiment`` and ``reproduce``
folders, ``train.toml`` of a training run.

A command that writes a run folder records the options it parsed (``typer.Context.params``)
as a small TOML file in it::

    # deconflict: `deconflict run THIS_FILE` reproduces this run
    command = "experiment capacity-sweep"

    [options]
    capacities = "1-11"
    tactical = "none,rule,marl"
    runs = 30

``deconflict run FILE`` turns the file back into that command line and runs it, so the options
go through exactly the parsing and checks of the command itself (one path, not two): a
value the command would refuse is refused the same way. Keys are the command's option names
without the dashes (``runs``, ``p-mac``, ``departure-error``); an unknown key is an
:class:`~deconflict.errors.InputError` naming it and the file.

Options that say where or on what the command runs, never what it computes
(:data:`NOT_RECORDED`), are not written; ``--out`` and ``--overwrite`` are ``run``'s own.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import typer

from deconflict.errors import InputError
from deconflict.folders import atomic_write_text

STUDY_FILE = "study.toml"
"""The replay file of an ``experiment <study>`` or ``reproduce`` folder."""
TRAIN_FILE = "train.toml"
"""The replay file of a training run folder."""

REPLAYABLE = (
    "experiment pmac",
    "experiment capacity-sweep",
    "experiment comparison",
    "experiment strategic-frontier",
    "experiment speed-curves",
    "reproduce",
    "train",
)
"""The commands whose folders hold a replay file (``simulate`` has ``experiment.toml``)."""

FOLDER_OPTIONS = ("out", "overwrite", "resume")
"""Where the run goes: given to ``deconflict run`` itself, never in the file."""
NOT_RECORDED = (*FOLDER_OPTIONS, "workers", "backend", "address")
"""Parameters left out of the file: where the run goes and what machine computes it (a
file may still set the last three; they never change results)."""

_HEADER = "# deconflict: `deconflict run THIS_FILE` reproduces this run\n"
_FILE_SUFFIXES = (".json", ".toml", ".csv", ".pt")


def command_name(ctx: typer.Context) -> str:
    """The command's words below the program name (``experiment capacity-sweep``)."""
    words: list[str] = []
    node: Any = ctx
    while node is not None and node.parent is not None:
        words.append(str(node.info_name))
        node = node.parent
    return " ".join(reversed(words))


def option_key(param: Any) -> str:
    """The key of an option in the file: its long name without the dashes (``p-mac``)."""
    return str(max(param.opts, key=len)).lstrip("-")


def _recorded(value: Any) -> Any:
    """A parsed option value as TOML data: paths (and strings naming an existing data
    file) absolute, so the file replays from any folder."""
    if isinstance(value, list | tuple):
        return [_recorded(v) for v in value]
    if isinstance(value, Path) or (
        isinstance(value, str) and value.endswith(_FILE_SUFFIXES) and Path(value).is_file()
    ):
        path = Path(value)
        return str(path.resolve()) if path.exists() else str(path)
    return value


def command_text(ctx: typer.Context) -> str:
    """The replay file of the command that ``ctx`` parsed."""
    import tomli_w

    options = {}
    for param in ctx.command.params:
        key, value = option_key(param), ctx.params.get(param.name)
        if key not in NOT_RECORDED and value is not None:
            options[key] = _recorded(value)
    return _HEADER + tomli_w.dumps({"command": command_name(ctx), "options": options})


def write_command_file(folder: Path, ctx: typer.Context, name: str = STUDY_FILE) -> Path:
    """Write the replay file of ``ctx``'s command into ``folder`` (atomically); its path."""
    path = Path(folder) / name
    atomic_write_text(path, command_text(ctx))
    return path


def set_option(path: Path, name: str, value: Any) -> None:
    """Change one option of an existing replay file (``train --resume --episodes N``)."""
    import tomli_w

    if not path.is_file():
        return
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data.setdefault("options", {})[name] = value
    atomic_write_text(path, _HEADER + tomli_w.dumps(data))


def is_command_file(data: dict[str, Any]) -> bool:
    """Whether TOML data is a replay file (it has ``command``), not an ``experiment.toml``."""
    return "command" in data


def replay_args(data: dict[str, Any], source: str, out: Path | None, overwrite: bool) -> list[str]:
    """The command line (without the program name) that a replay file describes, the
    file's folder as ``--out`` unless ``out`` is given.

    Raises:
        InputError: an unknown top-level key, command or option, or a value of a kind no
            option takes (a table, a list for a single value), naming it and ``source``.
    """
    for key in data:
        if key not in ("command", "options"):
            raise InputError(f"unknown key '{key}': use command and options", source=source)
    name = data["command"]
    if name not in REPLAYABLE:
        raise InputError(
            f"command {name!r} cannot be replayed: use one of {', '.join(REPLAYABLE)}",
            source=source,
        )
    options = data.get("options", {})
    if not isinstance(options, dict):
        raise InputError("[options] must be a table of the command's options", source=source)
    params = {option_key(p): p for p in _command(name).params}
    args = name.split()
    for key, value in options.items():
        if key in FOLDER_OPTIONS:
            raise InputError(
                f"[options] {key}: give it to `deconflict run` (--out, --overwrite) instead",
                source=source,
            )
        param = params.get(key)
        if param is None:
            known = ", ".join(sorted(k for k in params if k not in FOLDER_OPTIONS))
            raise InputError(
                f"unknown key '{key}' in [options] of `{name}`: use one of {known}",
                source=source,
            )
        args += _option_args(param, key, value, source)
    args += ["--out", str(out if out is not None else Path(source).resolve().parent)]
    return args + (["--overwrite"] if overwrite else [])


def _option_args(param: Any, key: str, value: Any, source: str) -> list[str]:
    flag = f"--{key}"
    if getattr(param, "is_flag", False):
        if not isinstance(value, bool):
            raise InputError(f"[options] {key} must be true or false (got {value!r})", source)
        off = list(getattr(param, "secondary_opts", None) or [])
        return [flag] if value else off[:1]
    values = value if isinstance(value, list) else [value]
    if isinstance(value, list) and not getattr(param, "multiple", False):
        raise InputError(f"[options] {key} takes one value, not a list", source=source)
    out: list[str] = []
    for v in values:
        if isinstance(v, dict | list | bool):
            raise InputError(f"[options] {key}: {v!r} is not a value of {flag}", source=source)
        out += [flag, str(v)]
    return out


def _command(name: str) -> Any:
    """The click command that ``name`` (``experiment capacity-sweep``) runs."""
    from deconflict.cli import app

    command: Any = typer.main.get_command(app)
    for word in name.split():
        ctx = typer.Context(command)
        command = command.get_command(ctx, word)
    return command


def replay(path: Path, data: dict[str, Any], out: Path | None, overwrite: bool) -> None:
    """Run the command that a replay file describes, as if typed (its exit code is ours)."""
    from deconflict.cli import app

    args = replay_args(data, str(path), out, overwrite)
    typer.main.get_command(app).main(args=args, prog_name="deconflict", standalone_mode=True)

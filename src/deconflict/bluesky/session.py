"""The BlueSky simulation of this process: found, started once, commanded loudly.

BlueSky keeps its whole simulation in module globals (``bluesky.traf``, ``bluesky.sim``,
``bluesky.stack``), so a process holds one, started by ``bluesky.init`` once; a
:class:`Session` wraps that one simulation and resets it between episodes.

BlueSky pitfalls handled here:

* In detached mode (no network), command errors are swallowed: the stack reports them
  through ``bluesky.net.send``, which does nothing there. A :class:`Session` replaces that
  ``send`` of the detached node with one that keeps the messages, and every command is
  processed at once and checked: an error raises :class:`BlueSkyCommandError` with the
  command and BlueSky's message, before any step flies wrong traffic.
* An unknown command stacked without a sender (as a scenario file's are) is silently passed
  on to a GUI that does not exist (sent as a ``STACK`` message). The session stacks its own
  commands with a sender, so BlueSky answers an unknown one with an error; a scenario file's
  unknown command is caught as the ``STACK`` message it becomes (only the view commands
  BlueSky itself sends to its GUI on a reset, :data:`GUI_COMMANDS`, are let through).
* An empty simulation does not advance time (it waits in INIT until there is traffic):
  :meth:`Session.reset` sets it to OP, so the clock runs before the first release.
* BlueSky prints progress and messages on stdout: the session sends them to stderr, so a
  command's ``--json`` output stays parseable.
* BlueSky writes a settings file, a navigation cache and output folders in its working
  directory (``~/bluesky`` by default): ours is :func:`workdir`, under the user's cache.
"""

from __future__ import annotations

import os
import sys
from contextlib import redirect_stdout
from pathlib import Path
from types import ModuleType
from typing import Any

from deconflict.errors import InputError

BLUESKY_VERSION = "1.1.1"
"""The BlueSky release this package is tested with."""
INSTALL_COMMAND = "pip install 'deconflict[bluesky]'"
"""How a user installs BlueSky next to deconflict."""
GUI_COMMANDS = ("PAN", "ZOOM")
"""Commands BlueSky passes to its (absent) GUI by itself: not errors."""
SENDER = b"deconflict"
"""Sender id of the session's own commands."""


class BlueSkyCommandError(InputError):
    """BlueSky refused a command (its message included)."""


def import_bluesky() -> ModuleType:
    """The ``bluesky`` module; a one-line :class:`InputError` with the install command when
    it is missing."""
    try:
        import bluesky
    except ImportError:
        raise InputError(
            f"BlueSky is not installed: {INSTALL_COMMAND} (bluesky-simulator {BLUESKY_VERSION})"
        ) from None
    return bluesky


def bluesky_available() -> bool:
    """Whether ``bluesky`` can be imported (tests skip on False)."""
    try:
        import_bluesky()
    except InputError:
        return False
    return True


def workdir() -> Path:
    """BlueSky's working folder: ``$DECONFLICT_BLUESKY_DIR``, else
    ``$XDG_CACHE_HOME/deconflict/bluesky`` (default ``~/.cache/deconflict/bluesky``)."""
    own = os.environ.get("DECONFLICT_BLUESKY_DIR")
    if own:
        return Path(own)
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "deconflict" / "bluesky"


class Session:
    """This process's BlueSky simulation, in detached mode."""

    def __init__(self) -> None:
        bs = import_bluesky()
        if getattr(bs, "traf", None) is None:  # bluesky.init has not run in this process
            folder = workdir()
            folder.mkdir(parents=True, exist_ok=True)
            with redirect_stdout(sys.stderr):
                bs.init(mode="sim", detached=True, workdir=str(folder))
        self.bs = bs
        self.messages: list[tuple[Any, Any]] = []
        """What BlueSky sent since the last check: (topic, data)."""
        bs.net.send = self._keep  # the detached node's send drops every message

    def _keep(self, topic: Any, data: Any = "", to_group: Any = b"") -> None:
        self.messages.append((topic, data))

    def reset(self, dt_s: float, setup: list[str]) -> None:
        """Empty the simulation, set the step ``dt_s`` [s], run ``setup`` commands, start the
        clock."""
        with redirect_stdout(sys.stderr):
            self.bs.sim.reset()
        self.command(f"DT {dt_s:g}", *setup)
        self.bs.sim.op()
        self.check("OP")

    def command(self, *lines: str) -> None:
        """Stack ``lines`` and process them now; raise on the first error."""
        if not lines:
            return
        self.bs.stack.stack(*lines, sender_id=SENDER)
        with redirect_stdout(sys.stderr):
            self.bs.stack.process()
        self.check("; ".join(lines))

    def step(self) -> None:
        """One BlueSky step (commands stacked by waypoints are processed in it)."""
        with redirect_stdout(sys.stderr):
            self.bs.sim.step()
        self.check("a simulation step")

    def check(self, what: str) -> None:
        """Raise :class:`BlueSkyCommandError` if BlueSky reported an error since the last check."""
        messages, self.messages = self.messages, []
        for topic, data in messages:
            name = topic.decode() if isinstance(topic, bytes) else str(topic)
            if name == "ECHO" and isinstance(data, dict) and data.get("flags", 0):
                text = str(data.get("text", "")).strip().replace("\n", " | ")
                raise BlueSkyCommandError(f"BlueSky refused {what}: {text}")
            if name == "STACK" and str(data).split(" ")[0].upper() not in GUI_COMMANDS:
                raise BlueSkyCommandError(
                    f"BlueSky does not know the command '{data}' (sent with {what}): "
                    "it would have ignored it silently"
                )

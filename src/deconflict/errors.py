"""Exceptions that carry a message meant for the user.

The CLI prints an :class:`InputError` as one paragraph and exits with code 2;
library callers can catch it like any ``ValueError``. A :class:`WorkerDied` is printed the
same way, with exit code 1: the input was fine, a process of the command's was lost.
"""


class InputError(ValueError):
    """Bad user input (a file, a field, an option), with a message saying what to fix."""

    def __init__(self, message: str, source: str | None = None) -> None:
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)


class WorkerDied(RuntimeError):
    """A worker process of a command ended before its work was done (killed, out of memory):
    the message says which work and what was kept."""

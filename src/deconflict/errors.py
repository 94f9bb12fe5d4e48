"""Exceptions that carry a message meant for the user.

The CLI prints an :class:`InputError` as one paragraph and exits with code 2;
library callers can catch it like any ``ValueError``.
"""


class InputError(ValueError):
    """Bad user input (a file, a field, an option), with a message saying what to fix."""

    def __init__(self, message: str, source: str | None = None) -> None:
        self.source = source
        super().__init__(f"{source}: {message}" if source else message)

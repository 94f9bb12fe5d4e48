"""Checks shared by the input files (network TOML, demand CSV): text, names and numbers.

Every check raises :class:`~deconflict.errors.InputError` naming the file (``source``),
the field and what to change, so that a hostile or merely broken file never reaches the
model as a traceback or, worse, as a silently wrong value.
"""

from __future__ import annotations

import math
import re
import unicodedata
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from deconflict.errors import InputError

MAX_FILE_BYTES = 64 * 2**20
"""Largest network or demand file read [bytes] (a million flights take about 30 MB)."""

MAX_ID_CHARS = 64
"""Longest id (flight, route, waypoint) a file may use [characters]."""

FORMULA_PREFIXES = ("=", "+", "-", "@")
"""First characters that make a spreadsheet read a CSV cell as a formula (CSV injection)."""

_DECIMAL = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
# Plain decimal notation only: Python's float() also takes "4_2.391", "inf", "nan",
# "infinity" and non-ASCII digits, none of which a CSV reader elsewhere would agree on.

_BAD_CATEGORIES = {"Cc", "Cf", "Cs", "Zl", "Zp"}
# Control, format (zero-width, bidi overrides), surrogate and line/paragraph separators:
# invisible or layout-changing characters that make two ids look alike or break a line.


def read_text(path: Path, what: str) -> str:
    """The file at ``path`` as text: UTF-8, an optional UTF-8 byte-order mark dropped.

    Args:
        path: the file.
        what: what the file is, for messages ("network file", "demand file").

    Raises:
        InputError: the file cannot be read, is over :data:`MAX_FILE_BYTES`, is UTF-16/32,
            is not UTF-8 or holds a NUL byte.
    """
    src = str(path)
    try:
        with path.open("rb") as fh:  # bounded, so /dev/zero or a huge file cannot hang us
            data = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror or exc}", source=src) from exc
    if len(data) > MAX_FILE_BYTES:
        raise InputError(
            f"the {what} is larger than {MAX_FILE_BYTES // 2**20} MiB: that is not a {what}",
            source=src,
        )
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise InputError(
            f"the {what} is UTF-16 (or UTF-32) encoded: save it as UTF-8 text", source=src
        )
    if b"\x00" in data:
        line, col = _position(data, data.index(b"\x00"))
        raise InputError(
            f"the {what} holds a NUL byte at line {line}, column {col}: it is a binary "
            "(or UTF-16) file, not UTF-8 text",
            source=src,
        )
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line, col = _position(data, exc.start)
        raise InputError(
            f"the {what} is not UTF-8 text: byte 0x{data[exc.start]:02x} at line {line}, "
            f"column {col} (a Latin-1/Windows-1252 or binary file?); save it as UTF-8",
            source=src,
        ) from None
    return text


def _position(data: bytes, offset: int) -> tuple[int, int]:
    """1-based (line, column in bytes) of byte ``offset`` of ``data``."""
    line = data.count(b"\n", 0, offset) + 1
    return line, offset - (data.rfind(b"\n", 0, offset) + 1) + 1


def check_id(value: str, field: str, source: str, *, csv_cell: bool = True) -> str:
    """``value`` if it is a usable id, else an :class:`InputError` naming ``field``.

    An id has 1 to :data:`MAX_ID_CHARS` characters, no control or invisible characters,
    no leading or trailing space and, when it ends up in a CSV cell (``csv_cell``), does
    not start with one of :data:`FORMULA_PREFIXES`.
    """
    if not value:
        raise InputError(f"{field} is empty: give it a name", source)
    if len(value) > MAX_ID_CHARS:
        raise InputError(
            f"{field} '{value[:20]}...' has {len(value)} characters; "
            f"at most {MAX_ID_CHARS} are allowed",
            source,
        )
    bad = bad_character(value)
    if bad is not None:
        raise InputError(f"{field} {ascii(value)} contains {bad}: use printable characters", source)
    if value != value.strip():
        raise InputError(f"{field} '{value}' starts or ends with a space: remove it", source)
    if csv_cell and value.startswith(FORMULA_PREFIXES):
        raise InputError(
            f"{field} '{value}' starts with '{value[0]}', which a spreadsheet reads as a "
            f"formula in the CSV files written from it; ids must not start with "
            f"{' '.join(FORMULA_PREFIXES)}",
            source,
        )
    return value


def bad_character(text: str, allow: str = "") -> str | None:
    """A description of the first control/invisible character of ``text`` (not in ``allow``)."""
    for ch in text:
        if ch not in allow and unicodedata.category(ch) in _BAD_CATEGORIES:
            return f"the control character U+{ord(ch):04X}"
    return None


def decimal(text: str, field: str, where: str, source: str, unit: str) -> float:
    """A finite number written in plain decimal notation (``42.5``, ``-3``, ``1.5e3``).

    Args:
        text: the cell, already stripped.
        field: the column or key, for messages.
        where: "line 7: " or "" — prefix of the message.
        source: the file.
        unit: unit for the example in the message ("seconds", "knots").
    """
    if not _DECIMAL.fullmatch(text):
        raise InputError(
            f"{where}{field} {ascii(text)} is not a plain decimal number ({unit}, e.g. 42.5; "
            "no underscores, inf, nan or hex)",
            source,
        )
    value = float(text)
    if not math.isfinite(value):
        raise InputError(f"{where}{field} {text} is too large to be a number", source)
    return value


def shown(value: object, limit: int = 40) -> str:
    """``value`` quoted for a message; escaped when it holds invisible characters, and cut short."""
    text = str(value)
    if bad_character(text) is not None:
        text = ascii(text)[1:-1]
    if len(text) > limit:
        text = text[:limit] + "..."
    return f"'{text}'"


def reject_unknown(data: Mapping[str, Any], allowed: set[str], where: str, source: str) -> None:
    """An :class:`InputError` naming the first key of ``data`` not in ``allowed`` (the
    table ``where``) and listing the allowed ones."""
    unknown = sorted(set(data) - allowed)
    if unknown:
        place = f"in [{where}] " if where else ""
        raise InputError(
            f"unknown key {shown(unknown[0])} {place}— allowed keys are "
            f"{', '.join(sorted(allowed))}",
            source,
        )


def number_in(
    value: Any, key: str, source: str, limits: tuple[float, float] | None = None, unit: str = ""
) -> float:
    """``value`` as a float; finite and, given ``limits``, within them (inclusive)."""
    number = None
    if isinstance(value, int | float) and not isinstance(value, bool):
        try:
            number = float(value)
        except OverflowError:  # an integer beyond float range
            number = None
    if number is None or not math.isfinite(number):
        raise InputError(f"'{key}' must be a finite number (got {shown(value)})", source)
    if limits is not None and not limits[0] <= number <= limits[1]:
        raise InputError(
            f"'{key}' must be between {limits[0]:.10g} and {limits[1]:.10g} {unit} "
            f"(got {number:g})",
            source,
        )
    return number

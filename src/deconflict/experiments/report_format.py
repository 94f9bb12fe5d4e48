"""How the report writes numbers and tables (the template's filters and its ``table``).

A missing value (None, NaN, a failed configuration) is always written ``–``, never ``nan``.

Tables come from :func:`md_table`, not ``DataFrame.to_markdown``: every cell is a string
formatted here already (``12.34 ± 1.20``, ``0.00 meets``), so ``tabulate`` would only add a
dependency and pad the columns, which makes every change of a number a change of its column.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

MISSING = "–"
"""What a missing value is written as."""


def num(x: Any) -> float:
    """``x`` as a float, NaN where it is None or not a number."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def fmt(value: Any, ci: Any = None, digits: int = 2) -> str:
    """``1,234.56 ± 1.20`` (thousands separated); ``–`` for a missing value."""
    v = num(value)
    if math.isnan(v):
        return MISSING
    text = f"{v:,.{digits}f}"
    c = num(ci)
    if not math.isnan(c):
        text += f" ± {c:,.{digits}f}"
    return text


def fixed(value: Any, digits: int = 2) -> str:
    """``1234.56`` (no thousands separator, as in the tables of both bases); ``–`` if missing."""
    v = num(value)
    return MISSING if math.isnan(v) else f"{v:.{digits}f}"


def cap(value: Any) -> str:
    """A capacity: ``7``, or ``none`` where no capacity qualifies (NaN)."""
    v = num(value)
    return "none" if math.isnan(v) else str(int(v))


def pct(ours: Any, paper: Any) -> str:
    """Relative difference ``+12 %`` of ours from the paper's; ``–`` if either is missing or
    the paper's is 0."""
    o, p = num(ours), num(paper)
    if not p or math.isnan(p) or math.isnan(o):
        return MISSING
    return f"{100.0 * (o - p) / p:+.0f} %"


def sig(value: Any, digits: int = 4) -> str:
    """``0.008017`` (``digits`` significant digits); ``–`` if missing."""
    v = num(value)
    return MISSING if math.isnan(v) else f"{v:.{digits}g}"


def sci(value: Any, digits: int = 3) -> str:
    """``5.038e-3`` (the way the paper writes its P(MAC|NMAC)); ``–`` if missing."""
    v = num(value)
    if math.isnan(v):
        return MISSING
    mantissa, exponent = f"{v:.{digits}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def g(value: Any) -> str:
    """A number in its shortest form: ``1000``, ``0.94``, ``1``; ``–`` if missing."""
    v = num(value)
    return MISSING if math.isnan(v) else f"{v:g}"


def times(value: Any, digits: int = 2) -> str:
    """A ratio ``0.95×``; ``–`` if missing."""
    v = num(value)
    return MISSING if math.isnan(v) else f"{v:.{digits}f}×"


def span(values: Iterable[Any]) -> str:
    """The range of ratios ``0.84–0.94×`` (one value where they agree); ``–`` if none."""
    vals = [v for v in map(num, values) if not math.isnan(v)]
    if not vals:
        return MISSING
    lo, hi = min(vals), max(vals)
    return f"{lo:.2f}×" if abs(hi - lo) < 0.005 else f"{lo:.2f}–{hi:.2f}×"


def md_table(header: Sequence[str], rows: Sequence[Sequence[str]], align: str = "") -> str:
    """A markdown table of formatted cells.

    Args:
        header: column titles.
        rows: one list of cells per row, as many as the header (a ``|`` in a cell is
            escaped, so ``P(MAC|NMAC)`` stays in its column).
        align: one letter per column, ``l`` (left) or ``r`` (right); by default the first
            column left and every other right.

    Raises:
        ValueError: a row or ``align`` does not match the header's length.
    """
    align = align or "l" + "r" * (len(header) - 1)
    if len(align) != len(header) or any(len(r) != len(header) for r in rows):
        raise ValueError(f"a table of {len(header)} columns got rows or alignment of another")
    sep = ["---:" if a == "r" else "---" for a in align]
    body = [[str(c).replace("|", "\\|") for c in line] for line in (header, *rows)]
    return "\n".join("| " + " | ".join(line) + " |" for line in (body[0], sep, *body[1:]))


FILTERS = {
    "fmt": fmt,
    "fixed": fixed,
    "cap": cap,
    "pct": pct,
    "g": g,
    "sig": sig,
    "sci": sci,
    "times": times,
    "span": span,
}
"""The template's filters: ``{{ value | fmt(ci, 1) }}``."""

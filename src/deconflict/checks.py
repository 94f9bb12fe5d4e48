"""Ranges of numeric settings, stated once and used by the configs, the CLI checks and ``--help``.

Light on purpose (no numpy): the CLI builds its option help from these before anything heavy
loads. A :class:`Range` says what is allowed in words (``str(r)``) and checks a value
(:meth:`Range.check`), raising :class:`~deconflict.errors.InputError` that names the setting,
the range and the value given. NaN and ±inf are outside every range.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

from deconflict.errors import InputError


@dataclass(frozen=True)
class Range:
    """An interval of allowed values (closed unless ``*_open``), with its unit for messages."""

    lo: float | None = None
    """Smallest allowed value (None = no lower bound)."""
    hi: float | None = None
    """Largest allowed value (None = no upper bound)."""
    lo_open: bool = False
    """``lo`` itself is not allowed."""
    hi_open: bool = False
    """``hi`` itself is not allowed."""
    unit: str = ""
    """Unit shown after the range (``s``, ``m``)."""
    label: str = ""
    """The range in words, where the interval notation would read badly."""

    def __str__(self) -> str:
        if self.label:
            return self.label
        unit = f" {self.unit}" if self.unit else ""
        if self.lo is not None and self.hi is not None:
            left, right = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
            return f"in {left}{self.lo:g}, {self.hi:g}{right}{unit}"
        if self.lo is not None:
            return f"{'>' if self.lo_open else '>='} {self.lo:g}{unit}"
        if self.hi is not None:
            return f"{'<' if self.hi_open else '<='} {self.hi:g}{unit}"
        return "a finite number"

    def contains(self, value: Any) -> bool:
        """Whether ``value`` is a finite real number inside the range."""
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
        value = value if isinstance(value, numbers.Integral) else float(value)
        if not isinstance(value, numbers.Integral) and not math.isfinite(value):
            return False
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return False
        return not (self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi))

    def check(self, name: str, value: Any) -> Any:
        """``value`` if inside the range, else :class:`InputError` naming ``name`` and the range.

        None passes (an option left out); callers check None separately where it is not allowed.
        """
        if value is None or self.contains(value):
            return value
        raise InputError(f"{name} must be {self} (got {value!r})")


POSITIVE_INT = Range(1)
"""Counts that must be at least one (runs, episodes, workers)."""
SEED = Range(0, 2**63 - 1, label="an integer in [0, 2^63)")
"""Root seeds: what ``numpy.random.SeedSequence`` and a TOML integer both hold."""
INTERVAL_S = Range(0, 86_400, lo_open=True, unit="s")
"""Mean inter-departure time λ per route [s]."""
FLIGHTS_PER_ROUTE = Range(1, 100_000)
"""Flights per route and episode (the simulator's memory check bounds the product with the
batch further)."""
BETA = Range(0, 1, lo_open=True)
"""ACAS X risk ratio β."""

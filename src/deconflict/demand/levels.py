"""Named demand levels (λ per route), light enough for the CLI's option help."""

from __future__ import annotations

import math

from deconflict.errors import InputError

DEMAND_LEVELS_S: dict[str, float] = {"high": 30.0, "medium": 60.0, "low": 120.0}
"""Mean inter-departure time λ per route for each named demand level [s]."""

OD_GENERATOR = "od"
"""Generator name for a scenario's origin-destination demand model (``<name>.demand.toml``,
:mod:`deconflict.demand.od`): each run draws its own day of the matrix."""
GENERATOR_NAMES = ("beta", "poisson", "uniform", OD_GENERATOR)
"""Every generator a run may name: :data:`~deconflict.demand.schedule.GENERATORS` (kept here,
without numpy, for the CLI's start-up; a test checks the two agree) and ``od``."""


def resolve_interval_s(level: str | None, interval_s: float | None) -> float:
    """λ [s] from a named level or an explicit value (the explicit value wins)."""
    if interval_s is not None:
        if not math.isfinite(interval_s) or interval_s <= 0:
            raise InputError(f"the mean departure interval must be > 0 s (got {interval_s})")
        return float(interval_s)
    if level is None:
        level = "high"
    if level not in DEMAND_LEVELS_S:
        raise InputError(
            f"unknown demand level '{level}': use one of {', '.join(DEMAND_LEVELS_S)} "
            "or give a custom interval in seconds"
        )
    return DEMAND_LEVELS_S[level]

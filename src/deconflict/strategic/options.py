"""Options shared by the strategic planners (SPEC §4)."""

from __future__ import annotations

from dataclasses import dataclass

from deconflict.checks import POSITIVE_INT, Range
from deconflict.errors import InputError

NO_DCB_SEPARATION_S = 20.0
"""Departure separation Δ at a vertiport without DCB [s] (SPEC §4)."""

ETA_MODES = ("geometry", "paper")
"""How the time from departure to each resource is estimated (see :mod:`.problem`)."""

WINDOW_S = Range(0, 86_400, lo_open=True, unit="s")
"""Allowed DCB window length W [s]."""
SEPARATION_S = Range(0, 3600, unit="s")
MIN_SPACING_S = Range(0, 3600, unit="s", lo_open=True)
"""Allowed departure separation Δ [s] (an hour between departures is already no traffic)."""
TIME_LIMIT_S = Range(0, 7 * 86_400, lo_open=True, unit="s")
"""Allowed MILP time limit [s]."""
MIP_GAP = Range(0, 1, hi_open=True)
"""Allowed relative MILP gap."""


@dataclass(frozen=True)
class StrategicOptions:
    """Options shared by the strategic planners (SPEC §4)."""

    capacity: int | None = None
    """Flights per window at every resource without its own capacity; None = no DCB limit."""
    window_s: float = 200.0
    """DCB window length W [s]."""
    separation_s: float | None = None
    """Departure separation Δ [s]; None = max(⌊W / C⌋, 20) with DCB, 20 without."""
    eta_mode: str = "geometry"
    """Estimated time to each resource: ``geometry`` (route length / cruise) or ``paper`` preset."""
    time_limit_s: float | None = None
    """MILP wall-clock limit [s]; None = solve to proven optimality."""
    resource_capacity: dict[str, int] | None = None
    """Capacity per resource by waypoint name, overriding ``capacity`` and the network file's;
    a waypoint on a route that the network does not list as a resource becomes one."""
    mip_gap: float = 0.0
    """Relative optimality gap at which the MILP may stop early; 0 = prove the optimum."""
    milp_max_binaries: int = 20_000
    """Largest MILP (binaries) built at once, local or final; when the final (proof) model
    would be larger, the plan is returned with its gap against the proven lower bound."""
    min_spacing_s: float | None = None
    """Minimum time between consecutive planned passages at every constrained resource [s],
    alongside the window capacity; None = none (the paper's window DCB only). With no capacity
    given, spacing alone constrains the resources of the network."""

    def __post_init__(self) -> None:
        POSITIVE_INT.check("capacity (--capacity, flights per window)", self.capacity)
        WINDOW_S.check("window_s (--window)", self.window_s)
        SEPARATION_S.check("separation_s (--separation)", self.separation_s)
        TIME_LIMIT_S.check("time_limit_s (--time-limit)", self.time_limit_s)
        if self.eta_mode not in ETA_MODES:
            raise InputError(
                f"unknown ETA mode '{self.eta_mode}': use one of {', '.join(ETA_MODES)}"
            )
        for name, cap in (self.resource_capacity or {}).items():
            if isinstance(cap, bool) or not isinstance(cap, int) or cap < 1:
                raise InputError(
                    f"capacity of resource '{name}' must be an integer >= 1 (got {cap!r})"
                )
        MIP_GAP.check("mip_gap (--mip-gap)", self.mip_gap)
        POSITIVE_INT.check("milp_max_binaries", self.milp_max_binaries)
        MIN_SPACING_S.check("min_spacing_s (--min-spacing)", self.min_spacing_s)

    @property
    def resolved_separation_s(self) -> float:
        """Δ actually used: the explicit value, else the authors' rule for ``capacity``."""
        return self.separation_for(self.capacity)

    def separation_for(self, capacity: int | None) -> float:
        """Δ for a DCB capacity C: the explicit value, else max(⌊W / C⌋, 20) (20 without C) [s]."""
        if self.separation_s is not None:
            return self.separation_s
        if capacity is None:
            return NO_DCB_SEPARATION_S
        return max(float(self.window_s // capacity), NO_DCB_SEPARATION_S)

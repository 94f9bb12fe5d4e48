"""Options shared by the strategic planners (SPEC §4)."""

from __future__ import annotations

from dataclasses import dataclass

from deconflict.checks import POSITIVE_INT, Range
from deconflict.errors import InputError

NO_DCB_SEPARATION_S = 20.0
"""Departure separation Δ at a vertiport without DCB [s] (SPEC §4)."""

STRATEGIC_METHODS = ("separation", "milp", "heuristic", "conflict-free", "conflict-free-online")
"""The planners' names (the registry's keys; a test keeps the two equal)."""
ETA_MODES = ("geometry", "paper")
"""How the time from departure to each resource is estimated (see :mod:`.problem`)."""

WINDOW_S = Range(0, 86_400, lo_open=True, unit="s")
"""Allowed DCB window length W [s]."""
SEPARATION_S = Range(0, 3600, unit="s")
MIN_SPACING_S = Range(0, 3600, unit="s", lo_open=True)
"""Allowed departure separation Δ [s] (an hour between departures is already no traffic)."""
TIME_LIMIT_S = Range(0, 7 * 86_400, lo_open=True, unit="s")
"""Allowed MILP time limit [s]."""
MIN_DISTANCE_M = Range(0, 100_000, lo_open=True, unit="m")
"""Allowed separation distance D of a conflict-free plan [m]."""
DEFAULT_MIN_DISTANCE_M = 500.0
"""D of a conflict-free plan when none is given: the well-clear distance (SPEC §3), so that a
conflict-free plan is one in which no nominal trajectory loses well clear, as a UTM strategic
deconfliction service defines a conflict."""
CONFLICT_FREE_TIME_LIMIT_S = 10.0
"""Time limit of the optimal conflict-free plan when none is given [s] (its big-M model rarely
proves optimality at 30 flights; the plan returned reports its gap)."""
MIP_GAP = Range(0, 1, hi_open=True)
"""Allowed relative MILP gap."""
ROBUST_QUANTILE = Range(0, 1, lo_open=True, hi_open=True)
"""Allowed quantile q of a robust plan's buffers."""
DEFAULT_ROBUST_QUANTILE = 0.95
"""q of a robust plan's buffers when an ETA model is given without one."""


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
    min_distance_m: float | None = None
    """Separation distance D that a conflict-free plan keeps between every pair of nominal
    trajectories [m]; None = :data:`DEFAULT_MIN_DISTANCE_M` (conflict-free methods only)."""
    eta_model: str | None = None
    """ETA-uncertainty model file (:mod:`.eta_model`) whose buffers widen every forbidden
    offset of a conflict-free plan (a robust plan); None = the nominal plan."""
    robust_quantile: float | None = None
    """Quantile q of the pair's relative passage-time error that each buffer covers, in (0, 1);
    None = :data:`DEFAULT_ROBUST_QUANTILE` (only with ``eta_model``)."""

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
        MIN_DISTANCE_M.check("min_distance_m (--min-distance)", self.min_distance_m)
        ROBUST_QUANTILE.check("robust_quantile (--robust-quantile)", self.robust_quantile)
        if self.robust_quantile is not None and self.eta_model is None:
            raise InputError(
                "--robust-quantile sizes the buffers of an ETA model: add --eta-model FILE "
                "(learnt with 'deconflict eta-model') or leave --robust-quantile out"
            )

    @property
    def resolved_robust_quantile(self) -> float:
        """q actually used by a robust plan."""
        q = self.robust_quantile
        return q if q is not None else DEFAULT_ROBUST_QUANTILE

    @property
    def resolved_min_distance_m(self) -> float:
        """D actually kept by a conflict-free plan [m]."""
        return self.min_distance_m if self.min_distance_m is not None else DEFAULT_MIN_DISTANCE_M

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


_APPLIES: tuple[tuple[str, str, frozenset[str]], ...] = (
    ("--capacity", "capacity", frozenset({"milp", "heuristic"})),
    ("--resource-capacity", "resource_capacity", frozenset({"milp", "heuristic"})),
    ("--min-spacing", "min_spacing_s", frozenset({"milp", "heuristic"})),
    ("--window", "window_s", frozenset({"milp", "heuristic"})),
    ("--eta-mode", "eta_mode", frozenset({"milp", "heuristic"})),
    ("--separation", "separation_s", frozenset({"separation", "milp", "heuristic"})),
    ("--min-distance", "min_distance_m", frozenset({"conflict-free", "conflict-free-online"})),
    ("--eta-model", "eta_model", frozenset({"conflict-free", "conflict-free-online"})),
    ("--time-limit", "time_limit_s", frozenset({"milp", "conflict-free"})),
    ("--mip-gap", "mip_gap", frozenset({"milp", "conflict-free"})),
    ("milp_max_binaries", "milp_max_binaries", frozenset({"milp"})),
)
"""Which strategic option each method uses: (option, field, methods)."""


def check_method_options(method: str, options: StrategicOptions, flag: str = "--strategic") -> None:
    """Refuse an option that ``method`` would ignore, naming the option and the methods that
    use it (a silently ignored option reads as a result)."""
    if method not in STRATEGIC_METHODS:
        raise InputError(
            f"unknown strategic method '{method}': use one of {', '.join(STRATEGIC_METHODS)}"
        )
    plain = StrategicOptions()
    for name, attr, methods in _APPLIES:
        if method not in methods and getattr(options, attr) != getattr(plain, attr):
            uses = " or ".join(f"{flag} {m}" for m in sorted(methods))
            raise InputError(
                f"{name} does nothing with {flag} {method}: it applies to {uses}; "
                "leave it out or change the method"
            )

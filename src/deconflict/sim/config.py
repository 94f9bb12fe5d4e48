"""Simulation settings: light (no numba, no numpy), so options can be checked before the
simulator loads."""

from __future__ import annotations

from dataclasses import dataclass

from deconflict.checks import Range
from deconflict.errors import InputError

ON_MAC_MODES = ("remove-both", "remove-follower", "continue")
"""What happens at a MAC (d < ``mac_m``): both aircraft leave the simulation at that instant
(the default: a collision ends both flights), only the follower does (the authors' code), or
both fly on through each other (the first releases of this package)."""

DT_S = Range(0, 60, lo_open=True, unit="s")
"""Allowed integration step [s]."""
DECISION_INTERVAL_S = Range(0, 3600, lo_open=True, unit="s")
"""Allowed decision interval [s] (also a whole multiple of the step)."""
THRESHOLD_M = Range(0, 100_000, lo_open=True, unit="m")
"""Allowed separation thresholds [m]."""
MAX_DURATION_S = Range(0, 7 * 86400, lo_open=True, unit="s")
"""Allowed episode time limit [s]."""
MARGIN_M = Range(0, 100_000, unit="m")
"""Allowed paper-basis flight-hours margin [m]."""


@dataclass(frozen=True)
class SimConfig:
    """Simulation settings (SI)."""

    dt_s: float = 1.0
    """Integration step [s]."""
    decision_interval_s: float = 5.0
    """Interval between decision instants (hooks, paper-convention counting) [s]."""
    lowc_m: float = 500.0
    """Loss-of-well-clear threshold [m]."""
    nmac_m: float = 150.0
    """Near-mid-air-collision threshold [m]."""
    mac_m: float = 10.0
    """Mid-air-collision threshold [m]."""
    max_duration_s: float = 4 * 3600.0
    """Episodes are cut at this simulated time; flights still airborne are reported as such [s]."""
    record_trajectories: bool = False
    """Keep position and speed of every flight at every step (memory ∝ batch × flights × steps)."""
    on_mac: str = "remove-both"
    """One of :data:`ON_MAC_MODES`. The collision instant is the pair's closest approach in the
    first step in which it comes within ``mac_m`` (at most one step after first contact); the
    follower is the flight that departed later (the higher slot on a tie)."""
    paper_hours_margin_m: float = 100.0
    """The paper basis' flight hours end this far past the last waypoint before the
    destination (SPEC §3.1; :meth:`RouteTable.paper_hours_end_m`) [m]."""

    def __post_init__(self) -> None:
        if self.on_mac not in ON_MAC_MODES:
            raise InputError(
                f"unknown on-MAC mode '{self.on_mac}': use one of {', '.join(ON_MAC_MODES)}"
            )
        DT_S.check("dt_s (--dt)", self.dt_s)
        DECISION_INTERVAL_S.check(
            "decision_interval_s (--decision-interval)", self.decision_interval_s
        )
        for name in ("lowc_m", "nmac_m", "mac_m"):
            THRESHOLD_M.check(name, getattr(self, name))
        MAX_DURATION_S.check("max_duration_s", self.max_duration_s)
        MARGIN_M.check("paper_hours_margin_m", self.paper_hours_margin_m)
        ratio = self.decision_interval_s / self.dt_s
        if self.decision_interval_s <= 0 or abs(ratio - round(ratio)) > 1e-9:
            raise InputError(
                f"decision_interval_s (--decision-interval, {self.decision_interval_s}) must be "
                f"a positive multiple of dt_s (--dt, {self.dt_s})"
            )
        if not 0 < self.mac_m < self.nmac_m < self.lowc_m:
            raise InputError("thresholds must satisfy 0 < mac_m < nmac_m < lowc_m")

    @property
    def steps_per_decision(self) -> int:
        """Integration steps per decision interval."""
        return round(self.decision_interval_s / self.dt_s)

    @property
    def thresholds_m(self) -> tuple[float, float, float]:
        """(LoWC, NMAC, MAC) thresholds [m]."""
        return (self.lowc_m, self.nmac_m, self.mac_m)

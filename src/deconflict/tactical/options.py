"""Options shared by the tactical methods (SPEC §5), and the detection modes they accept.

Light on purpose (no numpy, no numba): configs and the CLI check tactical options before
any simulation code loads. The methods themselves are named in :mod:`deconflict.methods`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from deconflict.checks import Range
from deconflict.errors import InputError

DETECTION_MODES = ("forward", "all")
"""Intruder detection: ``forward`` (Stackelberg, aircraft ahead only) or ``all`` in range
(see :mod:`deconflict.tactical.detection`)."""

OBSERVATION_RANGE_M = Range(0, 100_000, lo_open=True, unit="m")
"""Allowed observation range [m]."""
BOUNDARY_M = Range(0, 100_000, lo_open=True, unit="m")
"""Allowed rule-based separation boundaries d_ls, d_hs [m]."""


@dataclass(frozen=True)
class TacticalOptions:
    """Options shared by the tactical methods (SPEC §5)."""

    detection: str = "forward"
    """Intruder detection mode, one of :data:`DETECTION_MODES`."""
    observation_range_m: float = 1500.0
    """Intruders farther than this are not observed [m]."""
    preset: str | None = None
    """Method preset (e.g. the rule-based ``paper`` preset); None = the method's default."""
    d_ls_m: float | None = None
    """Rule-based low-separation boundary d_ls [m]; None = the preset's."""
    d_hs_m: float | None = None
    """Rule-based high-separation boundary d_hs [m]; None = the preset's."""
    model: Path | None = None
    """Learned policy file; None = the policy shipped with the package."""

    def __post_init__(self) -> None:
        if self.detection not in DETECTION_MODES:
            raise InputError(
                f"unknown detection mode '{self.detection}': "
                f"use one of {', '.join(DETECTION_MODES)}"
            )
        OBSERVATION_RANGE_M.check("observation_range_m (--obs-range)", self.observation_range_m)
        BOUNDARY_M.check("d_ls_m (--d-ls)", self.d_ls_m)
        BOUNDARY_M.check("d_hs_m (--d-hs)", self.d_hs_m)
        if self.d_ls_m is not None and self.d_hs_m is not None and self.d_ls_m >= self.d_hs_m:
            raise InputError(
                f"d_ls ({self.d_ls_m:g} m) must be smaller than d_hs ({self.d_hs_m:g} m): "
                "between them the rule holds speed (for the authors' single boundary use "
                "--rule-preset paper)"
            )

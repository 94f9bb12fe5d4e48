"""Tactical methods by name, and the options they share.

A tactical method is built into a :data:`~deconflict.sim.state.HookFactory`:
for each batch of episodes it makes the decision hooks that give speed
advisories. ``none`` makes no hooks (aircraft fly their cruise speed).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from deconflict.airspace.network import Network
from deconflict.errors import InputError
from deconflict.sim.simulator import SimConfig
from deconflict.sim.state import HookFactory

DETECTION_MODES = ("forward", "all")
"""Intruder detection: ``forward`` (Stackelberg, aircraft ahead only) or ``all`` in range."""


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
        if not self.observation_range_m > 0:
            raise InputError(f"observation range must be > 0 m (got {self.observation_range_m})")


TacticalBuilder = Callable[[TacticalOptions, Network, SimConfig], HookFactory | None]
"""Makes a method's hook factory for a network and simulation settings."""


def _none(options: TacticalOptions, network: Network, sim: SimConfig) -> HookFactory | None:
    return None


TACTICAL_METHODS: dict[str, TacticalBuilder] = {"none": _none}
"""Tactical method builders by name."""


def make_hook_factory(
    method: str, options: TacticalOptions, network: Network, sim: SimConfig
) -> HookFactory | None:
    """The hook factory of tactical ``method`` (None for ``none``)."""
    if method not in TACTICAL_METHODS:
        raise InputError(
            f"unknown tactical method '{method}': use one of {', '.join(sorted(TACTICAL_METHODS))}"
        )
    return TACTICAL_METHODS[method](options, network, sim)

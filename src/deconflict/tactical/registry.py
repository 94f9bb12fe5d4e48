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
from deconflict.tactical.detection import DETECTION_MODES
from deconflict.tactical.rule import build_rule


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
        for name, value in (("d_ls", self.d_ls_m), ("d_hs", self.d_hs_m)):
            if value is not None and not value > 0:
                raise InputError(f"{name} must be > 0 m (got {value})")
        if self.d_ls_m is not None and self.d_hs_m is not None and self.d_ls_m >= self.d_hs_m:
            raise InputError(
                f"d_ls ({self.d_ls_m:g} m) must be smaller than d_hs ({self.d_hs_m:g} m): "
                "between them the rule holds speed (for the authors' single boundary use "
                "--rule-preset paper)"
            )


TacticalBuilder = Callable[[TacticalOptions, Network, SimConfig], HookFactory | None]
"""Makes a method's hook factory for a network and simulation settings."""


def _none(options: TacticalOptions, network: Network, sim: SimConfig) -> HookFactory | None:
    # No hooks at all: the same as a policy that always holds
    # (:class:`~deconflict.tactical.policy.HoldPolicy`), without the per-decision work.
    return None


TACTICAL_METHODS: dict[str, TacticalBuilder] = {"none": _none, "rule": build_rule}
"""Tactical method builders by name."""


def _marl(options: TacticalOptions, network: Network, sim: SimConfig) -> HookFactory | None:
    # The learned policy lives in deconflict.rl, which imports this package; importing it
    # only when asked for keeps the dependency one way (tactical -> rl) at import time.
    from deconflict.rl.inference import build_marl

    return build_marl(options, network, sim)


TACTICAL_METHODS["marl"] = _marl


def make_hook_factory(
    method: str, options: TacticalOptions, network: Network, sim: SimConfig
) -> HookFactory | None:
    """The hook factory of tactical ``method`` (None for ``none``)."""
    if method not in TACTICAL_METHODS:
        raise InputError(
            f"unknown tactical method '{method}': use one of {', '.join(sorted(TACTICAL_METHODS))}"
        )
    return TACTICAL_METHODS[method](options, network, sim)

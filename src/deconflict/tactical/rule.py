"""Rule-based tactical deconfliction (SPEC §5; paper, "Rule-based Tactical Deconfliction").

With d the distance to the nearest intruder (by default the nearest aircraft
*ahead*, see :mod:`deconflict.tactical.detection`):

=========================  ============================
d < d_NMAC                 go to the minimum speed
d < d_ls                   slow down by Δv
d > d_hs, or no intruder   speed up by Δv (to a ceiling)
otherwise                  hold
=========================  ============================

Presets (:data:`RULE_PRESETS`):

``paper``
    the authors' code: one boundary, d_ls = d_hs = 1000 m. There is no hold
    band, so a follower whose gap sits near 1000 m slows down and speeds up
    by turns, changing its speed at almost every decision: the oscillation of
    the paper's Figure 8.
``default``
    the same rule with a hold band: d_ls = 900 m, d_hs = 1100 m, centred on
    the authors' boundary. 200 m is far more than a gap changes in one 5 s
    decision interval (≈ 15 m at the 6 kt spread of cruise speeds, ≈ 75 m
    even at a 30 kt closure), so a follower that reaches the band holds
    instead of alternating −Δv / +Δv. A wider band is not better: a follower
    then stays slow longer and compresses the traffic behind it (800/1200 m
    and 1000/1400 m gave more NMACs in our Monte Carlo runs).

Both speed up to the envelope's maximum (70 kt), not to the flight's own
cruise speed (64–70 kt): the paper's speed curves run "from maximum to
minimum", and with every free aircraft at the same speed in-trail gaps stop
shrinking (capping at cruise keeps the 6 kt spread and gave about twice the
estimated MACs with DCB C = 4). :class:`RuleConfig` keeps ``ceiling="cruise"``
for studies of the alternative.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from deconflict.airspace.network import AircraftPerformance, Network
from deconflict.errors import InputError
from deconflict.sim.simulator import SimConfig
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.options import TacticalOptions
from deconflict.tactical.policy import SPEED_CEILINGS, Advisory, Observation, PolicyHookFactory
from deconflict.units import KT_TO_MPS


@dataclass(frozen=True)
class RuleConfig:
    """Thresholds of the rule-based policy [m]."""

    d_ls_m: float
    """Low-separation boundary: slow down when the nearest intruder is closer [m]."""
    d_hs_m: float
    """High-separation boundary: speed up when it is farther (or there is none) [m]."""
    nmac_m: float = 150.0
    """Inside this distance go to the minimum speed at once [m]."""
    ceiling: str = "max"
    """Speeding up stops at the envelope's ``max`` or the flight's own ``cruise`` speed."""

    def __post_init__(self) -> None:
        if not 0 < self.nmac_m < self.d_ls_m <= self.d_hs_m:
            raise InputError(
                f"rule thresholds must satisfy 0 < d_NMAC ({self.nmac_m:g} m) < d_ls "
                f"({self.d_ls_m:g} m) <= d_hs ({self.d_hs_m:g} m)"
            )
        if self.ceiling not in SPEED_CEILINGS:
            raise InputError(
                f"unknown speed ceiling '{self.ceiling}': use one of {', '.join(SPEED_CEILINGS)}"
            )

    @property
    def hysteresis_m(self) -> float:
        """Width of the hold band d_hs − d_ls [m] (0 for the single-boundary rule)."""
        return self.d_hs_m - self.d_ls_m


AUTHORS_SLOW_RANGE_M = 1000.0
"""The authors' code issues one −Δv command per leader within this distance (and at least
10 m away) [m] (``rule_based_tactical.py`` in ``Shulu-Chen/bluesky``)."""
AUTHORS_CLEAR_M = 700.0
"""... and a +Δv command when no leader is this close or closer [m]: between 700 and 1000 m
both are issued in the same step, and both count."""
COMMAND_DETECTION_K = 8
"""Intruders the rule's detector keeps, so that the command count sees every leader in range."""

RULE_PRESETS: dict[str, RuleConfig] = {
    "default": RuleConfig(d_ls_m=900.0, d_hs_m=1100.0),
    "paper": RuleConfig(d_ls_m=1000.0, d_hs_m=1000.0),
}
"""Named rule settings (see the module docstring)."""


def resolve_rule_config(options: TacticalOptions, sim: SimConfig) -> RuleConfig:
    """The preset named in ``options`` with its explicit d_ls / d_hs overrides.

    Raises:
        InputError: unknown preset; overridden thresholds with d_ls >= d_hs; d_hs beyond
            the observation range (intruders between them could never be seen).
    """
    name = options.preset or "default"
    if name not in RULE_PRESETS:
        raise InputError(f"unknown rule preset '{name}': use one of {', '.join(RULE_PRESETS)}")
    preset = RULE_PRESETS[name]
    d_ls = preset.d_ls_m if options.d_ls_m is None else options.d_ls_m
    d_hs = preset.d_hs_m if options.d_hs_m is None else options.d_hs_m
    overridden = options.d_ls_m is not None or options.d_hs_m is not None
    if overridden and not d_ls < d_hs:
        raise InputError(
            f"d_ls ({d_ls:g} m) must be smaller than d_hs ({d_hs:g} m) (preset '{name}' has "
            f"d_ls = {preset.d_ls_m:g} m, d_hs = {preset.d_hs_m:g} m); for the authors' single "
            "boundary use --rule-preset paper"
        )
    if d_hs > options.observation_range_m:
        raise InputError(
            f"d_hs ({d_hs:g} m) exceeds the observation range ({options.observation_range_m:g} m):"
            " raise --obs-range or lower --d-hs"
        )
    return replace(preset, d_ls_m=d_ls, d_hs_m=d_hs, nmac_m=sim.nmac_m)


class RuleBasedPolicy:
    """The threshold rule as a :class:`~deconflict.tactical.policy.TacticalPolicy`."""

    def __init__(self, config: RuleConfig) -> None:
        """Use the thresholds of ``config``."""
        self.config = config

    def decide(self, nearest_m: np.ndarray) -> np.ndarray:
        """Advisory for a distance to the nearest intruder (+inf = none), same shape [int8]."""
        c = self.config
        d = np.asarray(nearest_m, dtype=float)
        return np.select(
            [d < c.nmac_m, d < c.d_ls_m, d > c.d_hs_m],
            [Advisory.MINIMUM, Advisory.SLOW_DOWN, Advisory.SPEED_UP],
            default=Advisory.HOLD,
        ).astype(np.int8)

    def act(self, observation: Observation) -> np.ndarray:
        """Advisories of every due aircraft from its nearest observed intruder."""
        adv = self.decide(observation.intruders.nearest_m)
        return np.where(observation.due, adv, np.int8(Advisory.HOLD))

    def commands(self, observation: Observation, aircraft: AircraftPerformance) -> np.ndarray:
        """Speed commands the authors' code would issue this step, per aircraft [int].

        Their rule stacks a +Δv when no leader is within 700 m and one −Δv per leader within
        1000 m (and at least 10 m), each counted when its target differs from the current
        speed rounded to whole knots. This is the paper basis' alert count (SPEC §3.1).
        """
        intr = observation.intruders
        near = intr.mask & (intr.distance_m <= AUTHORS_SLOW_RANGE_M) & (intr.distance_m >= 10.0)
        now_kt = np.round(observation.speed_mps / KT_TO_MPS)
        top_kt = round(aircraft.max_speed_mps / KT_TO_MPS)
        up = (intr.nearest_m > AUTHORS_CLEAR_M) & (now_kt < top_kt)
        down = near.sum(axis=-1) * (now_kt > round(aircraft.min_speed_mps / KT_TO_MPS))
        return np.where(observation.due, up.astype(np.int64) + down, 0)


def build_rule(options: TacticalOptions, network: Network, sim: SimConfig) -> PolicyHookFactory:
    """Hook factory of the rule-based method (registered as ``rule``)."""
    config = resolve_rule_config(options, sim)
    detector = IntruderDetector(
        network, options.detection, options.observation_range_m, k_max=COMMAND_DETECTION_K
    )
    return PolicyHookFactory(RuleBasedPolicy(config), detector, network.aircraft, config.ceiling)

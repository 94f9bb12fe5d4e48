"""The paper's reward R = R(s) + R(t) + R(a), as named terms with a weights dataclass.

One term goes beyond the paper: ``time_delay``, the airborne delay
accrued in the step, −η_d · max(0, 1 − v / v_cruise). Summed over a flight it is
η_d × (airborne delay / decision interval), like the step penalty's total, but it is paid
*when* the aircraft slows down: with γ = 0.95 the step penalty's cost of arriving later lies
far in the discounted future, so holding looks nearly free to the learner, and training
collapsed into airborne queues. ``delay_penalty=0`` gives the paper's reward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deconflict.checks import Range
from deconflict.errors import InputError
from deconflict.sim.state import ARRIVED, TrafficState

_WEIGHT = Range(0, 1000)
REWARD_RANGES: dict[str, Range] = {
    "nmac_penalty": _WEIGHT,
    "alpha": _WEIGHT,
    "step_penalty": _WEIGHT,
    "overtime_penalty": _WEIGHT,
    "max_time_factor": Range(0, 100, lo_open=True),
    "action_penalty": _WEIGHT,
    "delay_penalty": _WEIGHT,
    "nmac_m": Range(0, 100_000, lo_open=True, unit="m"),
    "lowc_m": Range(0, 100_000, lo_open=True, unit="m"),
}
"""Allowed value of each :class:`RewardWeights` field (penalties are magnitudes, >= 0)."""

REWARD_TERMS = ("safety_nmac", "safety_lowc", "time_step", "time_over", "time_delay", "action")
"""Names of the logged reward terms (R(s) split into its NMAC and LoWC parts)."""


@dataclass(frozen=True)
class RewardWeights:
    """Weights and thresholds of the reward (SPEC §5, paper §"Reward Function")."""

    nmac_penalty: float = 1.0
    """Penalty when the nearest intruder is inside the NMAC threshold."""
    alpha: float = 0.1
    """LoWC-band penalty −α + δ·d, δ = α / d_LoWC (continuous at d_LoWC)."""
    step_penalty: float = 0.01
    """η: penalty per decision step while flying."""
    overtime_penalty: float = 1.0
    """Penalty when the flight time exceeds T."""
    max_time_factor: float = 2.0
    """T as a multiple of the flight's nominal time (route length / cruise speed)."""
    action_penalty: float = 0.005
    """ψ: penalty per speed change."""
    delay_penalty: float = 0.05
    """η_d: penalty per decision step flown at speed v, times max(0, 1 − v / v_cruise)
    (beyond the paper; 0 = the paper's reward)."""
    nmac_m: float = 150.0
    """d_NMAC [m]."""
    lowc_m: float = 500.0
    """d_LoWC [m]."""
    nmac_interval: bool = False
    """The NMAC penalty also charges an agent whose pair was inside d_NMAC at any time of the
    interval just flown, not only at the decision instant (beyond the paper): the interval
    count of the NMAC metric. The paper's reward (False) measures distance at the instant
    only, so a pass inside 150 m between two decisions (1–3 s at crossing speeds) costs
    nothing. It counts the simulator's NMAC encounters, so ``nmac_m`` must be the
    simulator's NMAC threshold."""

    def __post_init__(self) -> None:
        for name, allowed in REWARD_RANGES.items():
            allowed.check(f"--reward {name}", getattr(self, name))
        if not isinstance(self.nmac_interval, bool):
            raise InputError(
                f"--reward nmac_interval must be true or false (got {self.nmac_interval!r})"
            )
        if not self.nmac_m < self.lowc_m:
            raise InputError(
                f"--reward nmac_m ({self.nmac_m:g} m) must be smaller than lowc_m "
                f"({self.lowc_m:g} m)"
            )

    @property
    def delta(self) -> float:
        """δ = α / d_LoWC [1/m]."""
        return self.alpha / self.lowc_m


def check_interval_threshold(weights: RewardWeights, nmac_m: float) -> None:
    """``--reward nmac_interval`` counts the simulator's NMAC encounters: its d_NMAC must be
    the simulator's ``nmac_m``."""
    if weights.nmac_interval and weights.nmac_m != nmac_m:
        raise InputError(
            f"--reward nmac_interval=true charges the simulator's NMAC encounters "
            f"({nmac_m:g} m): leave --reward nmac_m at {nmac_m:g} (got {weights.nmac_m:g})"
        )


def reward_terms(
    nearest_m: np.ndarray,
    changed: np.ndarray,
    overtime: np.ndarray,
    w: RewardWeights,
    speed_ratio: np.ndarray | None = None,
    passed: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Every reward term per agent (arrays of one shape).

    Args:
        nearest_m: distance to the nearest airborne neighbour (+inf if none) [m].
        changed: the agent's action changed its commanded speed [bool].
        overtime: the agent's flight time passed T at this step [bool].
        w: weights.
        speed_ratio: v / v_cruise of each agent at this step (None or NaN: no delay term).
        passed: the agent was inside d_NMAC of a neighbour during the interval and is not
            now (``w.nmac_interval``; None: nobody) [bool].
    """
    inside = nearest_m < w.nmac_m
    if passed is not None:
        inside = inside | passed
    band = ~inside & (nearest_m <= w.lowc_m)
    return {
        "safety_nmac": np.where(inside, -w.nmac_penalty, 0.0),
        "safety_lowc": np.where(band, -w.alpha + w.delta * np.where(band, nearest_m, 0.0), 0.0),
        "time_step": np.where(overtime, 0.0, -w.step_penalty),
        "time_over": np.where(overtime, -w.overtime_penalty, 0.0),
        "time_delay": _delay(speed_ratio, nearest_m.shape, w.delay_penalty),
        "action": np.where(changed, -w.action_penalty, 0.0),
    }


def _delay(ratio: np.ndarray | None, shape: tuple[int, ...], weight: float) -> np.ndarray:
    """−η_d · max(0, 1 − v / v_cruise); 0 where the ratio is unknown (NaN) or not given."""
    if ratio is None or weight == 0.0:
        return np.zeros(shape)
    return -weight * np.clip(1.0 - np.nan_to_num(ratio, nan=1.0), 0.0, None)


def speed_ratio(state: TrafficState) -> np.ndarray:
    """v / v_cruise of every slot, (batch, n_max); 1 (no delay) for arrived flights and
    padding slots (cruise speed not positive)."""
    flying = (state.cruise_mps > 0) & (state.status != ARRIVED)
    return np.divide(
        state.speed_mps, state.cruise_mps, out=np.ones_like(state.speed_mps), where=flying
    )

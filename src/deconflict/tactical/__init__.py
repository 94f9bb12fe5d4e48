"""Tactical deconfliction: speed advisories from rule-based and learned policies."""

from deconflict.tactical.detection import IntruderDetector, Intruders
from deconflict.tactical.policy import (
    Advisory,
    HoldPolicy,
    Observation,
    PolicyHook,
    PolicyHookFactory,
    TacticalPolicy,
)
from deconflict.tactical.registry import (
    DETECTION_MODES,
    TACTICAL_METHODS,
    TacticalOptions,
    make_hook_factory,
)
from deconflict.tactical.rule import RULE_PRESETS, RuleBasedPolicy, RuleConfig

__all__ = [
    "DETECTION_MODES",
    "RULE_PRESETS",
    "TACTICAL_METHODS",
    "Advisory",
    "HoldPolicy",
    "IntruderDetector",
    "Intruders",
    "Observation",
    "PolicyHook",
    "PolicyHookFactory",
    "RuleBasedPolicy",
    "RuleConfig",
    "TacticalOptions",
    "TacticalPolicy",
    "make_hook_factory",
]

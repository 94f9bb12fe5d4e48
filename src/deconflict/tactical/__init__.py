"""Tactical deconfliction: speed advisories from rule-based and learned policies."""

from deconflict._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "IntruderDetector": "detection",
        "Intruders": "detection",
        "Advisory": "policy",
        "HoldPolicy": "policy",
        "Observation": "policy",
        "PolicyHook": "policy",
        "PolicyHookFactory": "policy",
        "TacticalPolicy": "policy",
        "DETECTION_MODES": "options",
        "TacticalOptions": "options",
        "RULE_PRESETS": "rule",
        "RuleBasedPolicy": "rule",
        "RuleConfig": "rule",
    },
)

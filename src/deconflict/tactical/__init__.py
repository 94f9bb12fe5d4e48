"""Tactical deconfliction: speed advisories from rule-based and learned policies."""

from deconflict.tactical.registry import (
    DETECTION_MODES,
    TACTICAL_METHODS,
    TacticalOptions,
    make_hook_factory,
)

__all__ = ["DETECTION_MODES", "TACTICAL_METHODS", "TacticalOptions", "make_hook_factory"]

"""Demand: flight schedules, generators (beta, Poisson, uniform) and CSV files."""

from deconflict.demand.files import load_schedule, save_schedule
from deconflict.demand.schedule import (
    DEMAND_LEVELS_S,
    GENERATORS,
    Schedule,
    generate_schedule,
    resolve_interval_s,
)

__all__ = [
    "DEMAND_LEVELS_S",
    "GENERATORS",
    "Schedule",
    "generate_schedule",
    "load_schedule",
    "resolve_interval_s",
    "save_schedule",
]

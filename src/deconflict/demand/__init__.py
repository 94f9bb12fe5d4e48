"""Demand: flight schedules, generators (beta, Poisson, uniform, OD matrix) and CSV files."""

from deconflict._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "load_schedule": "files",
        "save_schedule": "files",
        "DEMAND_LEVELS_S": "levels",
        "ODDemand": "od",
        "generate_od_schedule": "od",
        "load_od_demand": "od",
        "peak_airborne": "od",
        "GENERATORS": "schedule",
        "GENERATOR_NAMES": "levels",
        "OD_GENERATOR": "levels",
        "Schedule": "schedule",
        "generate_schedule": "schedule",
        "resolve_interval_s": "levels",
    },
)

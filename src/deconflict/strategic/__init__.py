"""Strategic conflict management: departure separation and demand-capacity balancing."""

from deconflict.strategic.plan import NO_DCB_SEPARATION_S, DelayPlan, separate_departures

__all__ = ["NO_DCB_SEPARATION_S", "DelayPlan", "separate_departures"]

"""Metrics: per-flight / per-event / per-episode tables and Monte Carlo summaries."""

from deconflict.metrics.basis import (
    ACAS_X_RISK_RATIO,
    BASES,
    P_BASES,
    PAPER_P_MAC_GIVEN_NMAC,
    TLS_MAC_PER_100K_FH,
    Basis,
    MacModel,
    PMacValue,
    get_basis,
)
from deconflict.metrics.summary import (
    SUMMARY_METRICS,
    add_rates,
    estimate_p_mac_given_nmac,
    mean_ci95,
    risk_ratio,
    summarize,
)
from deconflict.metrics.tables import episode_table, event_table, flight_table, paper_counts

__all__ = [
    "ACAS_X_RISK_RATIO",
    "BASES",
    "P_BASES",
    "Basis",
    "PMacValue",
    "get_basis",
    "PAPER_P_MAC_GIVEN_NMAC",
    "SUMMARY_METRICS",
    "TLS_MAC_PER_100K_FH",
    "MacModel",
    "add_rates",
    "episode_table",
    "estimate_p_mac_given_nmac",
    "event_table",
    "flight_table",
    "mean_ci95",
    "paper_counts",
    "risk_ratio",
    "summarize",
]

"""Metrics: per-flight / per-event / per-episode tables and Monte Carlo summaries."""

from deconflict._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "ACAS_X_RISK_RATIO": "basis",
        "BASES": "basis",
        "P_BASES": "basis",
        "PAPER_P_MAC_GIVEN_NMAC": "basis",
        "TLS_MAC_PER_100K_FH": "basis",
        "Basis": "basis",
        "MacModel": "basis",
        "PMacValue": "basis",
        "get_basis": "basis",
        "SUMMARY_METRICS": "summary",
        "add_rates": "summary",
        "estimate_p_mac_given_nmac": "summary",
        "mean_ci95": "summary",
        "risk_ratio": "summary",
        "summarize": "summary",
        "episode_table": "tables",
        "event_table": "tables",
        "flight_table": "tables",
        "paper_counts": "tables",
    },
)

"""Safety and efficiency metrics over Monte Carlo runs (SPEC §3), with 95 % confidence intervals."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from deconflict.errors import InputError

PAPER_P_MAC_GIVEN_NMAC = 5.038e-3
"""P(MAC | NMAC) the paper estimated from 200 unmitigated runs."""
ACAS_X_RISK_RATIO = 0.005
"""β: P(NMAC with ACAS X) / P(NMAC without), from Katz (2022) table 5 (the paper's choice)."""
TLS_MAC_PER_100K_FH = 0.94
"""Target level of safety: estimated MACs per 100,000 flight hours."""


@dataclass(frozen=True)
class MacModel:
    """How estimated MACs are derived from observed NMACs: E[N_MAC] = P(MAC|NMAC) · β · N_NMAC."""

    p_mac_given_nmac: float = PAPER_P_MAC_GIVEN_NMAC
    """P(MAC | NMAC) [-]: the paper's value, or one from :func:`estimate_p_mac_given_nmac`."""
    risk_ratio_beta: float = ACAS_X_RISK_RATIO
    """β, the ACAS X risk ratio [-]."""

    def __post_init__(self) -> None:
        for name in ("p_mac_given_nmac", "risk_ratio_beta"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise InputError(f"{name} must lie in [0, 1] (got {value})")


def estimate_p_mac_given_nmac(episodes: pd.DataFrame) -> float:
    """P(MAC|NMAC) from unmitigated runs: MAC encounters ÷ NMAC pair-steps (SPEC §3), pooled.

    Raises:
        InputError: no NMAC was observed, so the ratio is undefined.
    """
    nmac = int(episodes["nmac_pair_steps"].sum())
    if nmac == 0:
        raise InputError(
            "no NMAC in these runs: P(MAC|NMAC) cannot be estimated; run more episodes"
        )
    return float(episodes["mac_encounters"].sum()) / nmac


def add_rates(episodes: pd.DataFrame, mac: MacModel) -> pd.DataFrame:
    """Per-episode rates per flight hour (both conventions) and estimated MACs per 1e5 fh."""
    out = episodes.copy()
    fh = out["flight_hours"].to_numpy(dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        for level in ("lowc", "nmac", "mac"):
            out[f"{level}_per_fh"] = np.where(fh > 0, out[f"{level}_pair_steps"] / fh, np.nan)
            out[f"{level}_encounters_per_fh"] = np.where(
                fh > 0, out[f"{level}_encounters"] / fh, np.nan
            )
    scale = mac.p_mac_given_nmac * mac.risk_ratio_beta * 1e5
    out["mac_est_per_100k_fh"] = scale * out["nmac_per_fh"]
    out["mac_est_encounters_per_100k_fh"] = scale * out["nmac_encounters_per_fh"]
    out["mac_events"] = out["mac_encounters"]
    return out


SUMMARY_METRICS = (
    "flights",
    "flight_hours",
    "lowc_per_fh",
    "nmac_per_fh",
    "mac_per_fh",
    "mac_est_per_100k_fh",
    "lowc_encounters_per_fh",
    "nmac_encounters_per_fh",
    "mac_encounters_per_fh",
    "mac_est_encounters_per_100k_fh",
    "mac_events",
    "ground_delay_s",
    "airborne_delay_s",
    "alerts_per_flight",
)
"""Metrics reported as mean and 95 % CI over runs, in report order."""


def mean_ci95(values: np.ndarray) -> tuple[float, float]:
    """Mean and half-width of the Student-t 95 % confidence interval (NaN for < 2 values)."""
    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    if x.size == 0:
        return float("nan"), float("nan")
    mean = float(x.mean())
    if x.size < 2:
        return mean, float("nan")
    half = float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size))
    return mean, half


def summarize(episodes: pd.DataFrame, mac: MacModel) -> dict[str, float]:
    """Means over runs and ``*_ci95`` half-widths of :data:`SUMMARY_METRICS`."""
    if episodes.empty or episodes["flights"].sum() == 0:
        raise InputError("no flights were simulated, so there are no metrics to report")
    rates = add_rates(episodes, mac)
    out: dict[str, float] = {"runs": float(len(rates))}
    for name in SUMMARY_METRICS:
        mean, half = mean_ci95(rates[name].to_numpy())
        out[name] = mean
        out[f"{name}_ci95"] = half
    out["p_mac_given_nmac"] = mac.p_mac_given_nmac
    out["risk_ratio_beta"] = mac.risk_ratio_beta
    out["unfinished_flights"] = float(rates["unfinished_flights"].sum())
    return out


def risk_ratio(mac_est: float, baseline_mac_est: float) -> float:
    """Estimated MACs of a method ÷ estimated MACs without intervention at the same demand.

    NaN when the baseline has no estimated MACs (the ratio is undefined).
    """
    if baseline_mac_est <= 0:
        return float("nan")
    return mac_est / baseline_mac_est

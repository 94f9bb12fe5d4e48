"""Safety and efficiency metrics over Monte Carlo runs (SPEC §3), with 95 % confidence intervals."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from deconflict.errors import InputError
from deconflict.metrics.basis import (
    BASES,
    P_BASES,
    TLS_MAC_PER_100K_FH,
    Basis,
    MacModel,
    estimate_p,
)
from deconflict.metrics.verdict import t_quantile, tls_verdict


def estimate_p_mac_given_nmac(episodes: pd.DataFrame, p_basis: str = "encounter") -> float:
    """P(MAC|NMAC) from unmitigated runs on ``p_basis``: MACs ÷ NMAC counts, pooled.

    Raises:
        InputError: no NMAC was observed, so the ratio is undefined.
    """
    return estimate_p(episodes, p_basis)


def add_rates(
    episodes: pd.DataFrame, mac: MacModel, basis: Basis = BASES["default"]
) -> pd.DataFrame:
    """Per-episode rates per flight hour and estimated MACs per 1e5 fh, on ``basis``.

    ``*_per_fh`` count the basis' ``rate_count`` per its ``hours``; ``*_encounters_per_fh``
    count encounters per the same hours; ``mac_est_per_100k_fh`` multiplies the basis' NMAC
    count by its P(MAC|NMAC); ``mac_est_encounters_per_100k_fh`` multiplies NMAC encounters by
    the per-encounter P (NaN if none is known). ``alerts_per_flight`` is the basis' alert count.
    """
    out = episodes.copy()
    fh = out[basis.hours].to_numpy(dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        per_h = np.where(fh > 0, 1.0 / fh, np.nan)
    for level in ("lowc", "nmac", "mac"):
        out[f"{level}_per_fh"] = out[f"{level}_{basis.rate_count}"] * per_h
        out[f"{level}_encounters_per_fh"] = out[f"{level}_encounters"] * per_h
    scale = mac.require(basis).value * mac.risk_ratio_beta * 1e5
    out["mac_est_per_100k_fh"] = scale * out[P_BASES[basis.estimate_p_basis]] * per_h
    p_enc = mac.p("encounter")
    out["mac_est_encounters_per_100k_fh"] = (
        p_enc.value * mac.risk_ratio_beta * 1e5 * out["nmac_encounters"] * per_h
        if p_enc is not None
        else np.nan
    )
    out["mac_events"] = out["mac_encounters"]
    out["alerts_per_flight"] = out[basis.alerts]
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
    "collided_flights",
    "ground_delay_s",
    "airborne_delay_s",
    "alerts_per_flight",
    "commands_per_flight",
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
    half = t_quantile(0.975, x.size - 1) * float(x.std(ddof=1)) / float(np.sqrt(x.size))
    return mean, half


def summarize(
    episodes: pd.DataFrame,
    mac: MacModel,
    basis: Basis = BASES["default"],
    tls: float = TLS_MAC_PER_100K_FH,
    alpha: float = 0.05,
) -> dict[str, Any]:
    """Means over runs and ``*_ci95`` half-widths of :data:`SUMMARY_METRICS` on ``basis``,
    and the TLS verdict (:func:`~deconflict.metrics.verdict.tls_verdict`, one-sided bounds at
    1 − ``alpha``)."""
    if episodes.empty or episodes["flights"].sum() == 0:
        raise InputError("no flights were simulated, so there are no metrics to report")
    rates = add_rates(episodes, mac, basis)
    out: dict[str, Any] = {"runs": float(len(rates))}
    for name in SUMMARY_METRICS:
        mean, half = mean_ci95(rates[name].to_numpy())
        out[name] = mean
        out[f"{name}_ci95"] = half
    p = mac.require(basis)
    scale = p.value * mac.risk_ratio_beta * 1e5
    verdict = tls_verdict(
        rates[P_BASES[basis.estimate_p_basis]].to_numpy(),
        rates[basis.hours].to_numpy(),
        scale,
        tls,
        alpha,
    )
    out["basis"] = basis.name
    out["tls_verdict"] = verdict.verdict
    out["mac_est_pooled_per_100k_fh"] = verdict.estimate
    out["mac_est_upper95_per_100k_fh"] = verdict.upper
    out["mac_est_lower95_per_100k_fh"] = verdict.lower
    out["tls_runs_needed"] = verdict.runs_needed
    out["tls_nmac_count"] = verdict.nmac_count
    out["p_mac_given_nmac"] = p.value
    out["p_mac_basis"] = p.basis
    out["p_mac_source"] = p.source
    out["nmac_count_basis"] = basis.estimate_p_basis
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

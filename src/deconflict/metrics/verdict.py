"""TLS verdicts with confidence: meets, fails or undecided, and how many runs would decide.

An estimated MAC rate is ``scale · N / H`` with N the NMAC count of the basis, H the flight
hours and ``scale = P(MAC|NMAC) · β · 1e5``. Its one-sided bounds at level 1 − α are the
more cautious of two:

- exact Poisson (Garwood) bounds on the pooled count N over all runs — right when NMACs are
  rare and nearly independent, and defined when none was seen (N = 0 still has an upper
  bound, −ln α ≈ 3.0 NMACs);
- Student-t bounds on the mean of the per-run rates — right when NMACs cluster in a few runs.

P(MAC|NMAC) is taken as a known constant (its own bootstrap interval is reported with it).
"Meets the TLS" means the upper bound is below the TLS, "fails" that the lower bound is
above it; anything else is undecided.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

VERDICTS = ("meets", "fails", "undecided")
"""Possible verdicts."""

MAX_RUNS_NEEDED = 10**7
"""Runs-needed estimates stop here (reported as this number: "more than")."""


@dataclass(frozen=True)
class Verdict:
    """A TLS verdict and what it rests on."""

    verdict: str
    """One of :data:`VERDICTS`."""
    estimate: float
    """Pooled estimate scale · ΣN / ΣH [MAC / 1e5 fh]."""
    lower: float
    """One-sided lower bound at ``confidence`` [MAC / 1e5 fh]."""
    upper: float
    """One-sided upper bound at ``confidence`` [MAC / 1e5 fh]."""
    confidence: float
    """Level of each one-sided bound (0.95 unless adjusted for repeated looks)."""
    nmac_count: float
    """ΣN: NMACs counted on the basis, over all runs."""
    flight_hours: float
    """ΣH [h]."""
    runs: int
    """Runs behind the verdict."""
    runs_needed: int | None
    """For an undecided verdict: runs that would decide it if the observed rate held
    (None when decided)."""

    def as_dict(self) -> dict[str, Any]:
        """Fields as a plain dict."""
        return asdict(self)


def t_quantile(p: float, df: float) -> float:
    """Quantile ``p`` of Student's t with ``df`` degrees of freedom (``scipy.stats.t.ppf``).

    ``scipy.special`` is imported here, not ``scipy.stats``: the same functions, without the
    half second that ``scipy.stats`` takes to import (issue 14).
    """
    from scipy import special

    return float(special.stdtrit(df, p))


def chi2_quantile(p: float, k: float) -> float:
    """Quantile ``p`` of the chi-square law with ``k`` degrees of freedom
    (``scipy.stats.chi2.ppf``)."""
    from scipy import special

    return float(special.chdtri(k, 1.0 - p))


def poisson_bounds(n: float, alpha: float) -> tuple[float, float]:
    """Exact one-sided (lower, upper) bounds at level 1 − alpha on a Poisson mean, count ``n``."""
    lower = 0.0 if n <= 0 else chi2_quantile(alpha, 2 * n) / 2
    upper = chi2_quantile(1 - alpha, 2 * n + 2) / 2
    return lower, upper


def _t_bounds(values: np.ndarray, alpha: float) -> tuple[float, float]:
    x = values[np.isfinite(values)]
    if x.size < 2:
        return 0.0, math.inf
    half = t_quantile(1 - alpha, x.size - 1) * float(x.std(ddof=1)) / math.sqrt(x.size)
    return max(0.0, float(x.mean()) - half), float(x.mean()) + half


def _decide(lower: float, upper: float, tls: float) -> str:
    if upper < tls:
        return "meets"
    if lower > tls:
        return "fails"
    return "undecided"


def runs_needed(
    count: float, hours: float, runs: int, scale: float, tls: float, alpha: float
) -> int:
    """Runs after which the Poisson bound would decide, if counts and hours per run held."""
    if runs < 1 or hours <= 0:
        return MAX_RUNS_NEEDED
    rate, hours_per_run = count / hours, hours / runs

    def decided(m: int) -> bool:
        n_m, h_m = rate * hours_per_run * m, hours_per_run * m
        lo, hi = poisson_bounds(n_m, alpha)
        return _decide(scale * lo / h_m, scale * hi / h_m, tls) != "undecided"

    hi = runs
    while not decided(hi):
        if hi >= MAX_RUNS_NEEDED:
            return MAX_RUNS_NEEDED
        hi = min(2 * hi, MAX_RUNS_NEEDED)
    lo = max(runs, hi // 2)
    while lo < hi:  # smallest m in [lo, hi] that decides
        mid = (lo + hi) // 2
        if decided(mid):
            hi = mid
        else:
            lo = mid + 1
    return hi


def tls_verdict(
    counts: np.ndarray,
    hours: np.ndarray,
    scale: float,
    tls: float,
    alpha: float = 0.05,
) -> Verdict:
    """The verdict of runs with NMAC ``counts`` and flight ``hours`` (one entry per run).

    Args:
        counts: NMACs per run on the basis, shape (runs,).
        hours: flight hours per run on the basis, shape (runs,) [h].
        scale: P(MAC|NMAC) · β · 1e5 [MAC / 1e5 NMAC-count].
        tls: target level of safety [MAC / 1e5 fh].
        alpha: one-sided error of each bound.
    """
    counts = np.asarray(counts, dtype=float)
    hours = np.asarray(hours, dtype=float)
    n, h = float(counts.sum()), float(hours.sum())
    p_lo, p_hi = poisson_bounds(n, alpha)
    with np.errstate(divide="ignore", invalid="ignore"):
        per_run = np.where(hours > 0, scale * counts / hours, np.nan)
    t_lo, t_hi = _t_bounds(per_run, alpha)
    lower = min(scale * p_lo / h, t_lo) if h > 0 else 0.0
    upper = max(scale * p_hi / h, t_hi) if h > 0 else math.inf
    verdict = _decide(lower, upper, tls)
    needed = None
    if verdict == "undecided":
        needed = runs_needed(n, h, len(counts), scale, tls, alpha)
    return Verdict(
        verdict=verdict,
        estimate=scale * n / h if h > 0 else math.nan,
        lower=lower,
        upper=upper,
        confidence=1 - alpha,
        nmac_count=n,
        flight_hours=h,
        runs=len(counts),
        runs_needed=needed,
    )

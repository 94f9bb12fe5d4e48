"""Bases, P(MAC|NMAC) per basis, and TLS verdicts with confidence."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from deconflict.errors import InputError
from deconflict.experiments.studies import pmac_estimate
from deconflict.metrics.basis import (
    BASES,
    MacModel,
    PMacValue,
    get_basis,
    parse_p_mac,
    resolve_mac_model,
)
from deconflict.metrics.verdict import poisson_bounds, runs_needed, tls_verdict


def synthetic_log() -> pd.DataFrame:
    """Three runs with known counts on every basis."""
    return pd.DataFrame(
        {
            "mac_encounters": [1, 0, 2],
            "nmac_encounters": [4, 2, 4],
            "nmac_pair_steps": [10, 5, 15],
            "nmac_samples_1s": [40, 20, 40],
            "nmac_samples": [8, 4, 8],
        }
    )


def test_estimator_on_a_synthetic_log_with_known_counts():
    est = pmac_estimate(synthetic_log(), resamples=200)
    b = est["bases"]
    assert b["encounter"]["p_mac_given_nmac"] == pytest.approx(3 / 10)
    assert b["interval"]["p_mac_given_nmac"] == pytest.approx(3 / 30)
    assert b["sample_1s"]["p_mac_given_nmac"] == pytest.approx(3 / 100)
    assert b["sample_decision"]["p_mac_given_nmac"] == pytest.approx(3 / 20)
    assert est["p_mac_given_nmac"] == pytest.approx(0.3)  # the default basis: per encounter
    for v in b.values():
        assert v["ci95_low"] <= v["p_mac_given_nmac"] <= v["ci95_high"]
    assert est["ratio_to_paper"] == pytest.approx(0.03 / 5.038e-3)


def test_consistent_estimate_of_unmitigated_traffic_is_beta_times_the_macs():
    """On any basis, P_b · β · N_b over the calibration runs gives back β · MACs."""
    log = synthetic_log()
    est = pmac_estimate(log, resamples=10)["bases"]
    for name, column in (("encounter", "nmac_encounters"), ("interval", "nmac_pair_steps")):
        total = est[name]["p_mac_given_nmac"] * 0.005 * log[column].sum()
        assert total == pytest.approx(0.005 * log["mac_encounters"].sum())


def test_p_mac_values_are_checked_with_their_basis_and_scenario(tmp_path):
    default = BASES["default"]
    assert parse_p_mac("0.2", default, "icm-paper-v1").basis == "encounter"
    with pytest.raises(InputError, match=r"\(0, 1\]"):
        parse_p_mac("0", default, "icm-paper-v1")
    with pytest.raises(InputError, match=r"\(0, 1\]"):
        parse_p_mac("1.5", default, "icm-paper-v1")
    with pytest.raises(InputError, match="'sample_1s' basis.*'encounter' basis"):
        parse_p_mac("paper", default, "icm-paper-v1")
    with pytest.raises(InputError, match="'interval' basis"):
        parse_p_mac("0.03:interval", default, "icm-paper-v1")
    assert parse_p_mac("paper", BASES["paper"], "icm-paper-v1").value == 5.038e-3
    other = tmp_path / "other.pmac.json"
    other.write_text(
        json.dumps(
            {
                "scenario": "city",
                "runs": 10,
                "bases": {
                    "encounter": {
                        "p_mac_given_nmac": 0.1,
                        "ci95_low": 0.05,
                        "ci95_high": 0.2,
                        "mac": 1,
                        "nmac": 10,
                    }
                },
            }
        )
    )
    with pytest.raises(InputError, match="'city', not on 'icm-paper-v1'"):
        parse_p_mac(str(other), default, "icm-paper-v1")
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(InputError, match="not a P\\(MAC\\|NMAC\\) file"):
        parse_p_mac(str(broken), default, "icm-paper-v1")
    with pytest.raises(InputError, match="unknown basis"):
        get_basis("sampled")


def test_fallback_to_the_reference_scenario_is_named(tmp_path):
    ref = tmp_path / "ref.pmac.json"
    ref.write_text(
        json.dumps(
            {
                "scenario": "icm-paper-v1",
                "runs": 10,
                "bases": {
                    "encounter": {
                        "p_mac_given_nmac": 0.25,
                        "ci95_low": 0.2,
                        "ci95_high": 0.3,
                        "mac": 5,
                        "nmac": 20,
                    }
                },
            }
        )
    )
    model = resolve_mac_model(None, BASES["default"], "my-city", None, fallback=ref)
    p = model.require(BASES["default"])
    assert p.value == 0.25 and "'my-city' has none" in p.source
    with pytest.raises(InputError, match="no P\\(MAC\\|NMAC\\) measured"):
        MacModel().require(BASES["default"])
    with pytest.raises(InputError):
        PMacValue(float("nan"), "encounter", "x")


def test_poisson_bounds_exact_values():
    lo, hi = poisson_bounds(0, 0.05)
    assert lo == 0.0 and hi == pytest.approx(-np.log(0.05))  # 2.996: the "rule of three"
    lo, hi = poisson_bounds(10, 0.05)
    assert lo == pytest.approx(5.425, abs=1e-3) and hi == pytest.approx(16.962, abs=1e-3)


def test_verdicts_meet_fail_and_undecided():
    hours = np.full(30, 3.0)
    scale = 10.0  # est. MAC per 1e5 fh per (NMAC per fh)
    assert tls_verdict(np.zeros(30), hours, scale, 0.94).verdict == "meets"  # 10·3/90 = 0.33
    fails = tls_verdict(np.full(30, 2.0), hours, scale, 0.94)
    assert fails.verdict == "fails" and fails.lower > 0.94
    one = tls_verdict(np.r_[np.zeros(29), 8.0], hours, scale, 0.94)
    assert one.verdict == "undecided" and one.runs_needed > 30
    # the runs-needed estimate is what it says: at that many runs the Poisson bound decides
    n = runs_needed(8.0, 90.0, 30, scale, 0.94, 0.05)
    rate = 8.0 / 90.0
    lo, hi = poisson_bounds(rate * 3.0 * n, 0.05)
    assert scale * hi / (3.0 * n) < 0.94 or scale * lo / (3.0 * n) > 0.94


def test_sequential_verdict_on_synthetic_poisson_data_stops_and_is_right():
    """--runs auto's rule (Bonferroni over the looks): stops before the cap and is right in at
    least 95 % of repetitions, for rates well below and well above the TLS."""
    rng = np.random.default_rng(7)
    scale, tls, step, looks, hours_per_run = 10.0, 0.94, 30, 20, 3.0
    for true_rate, truth in ((0.02, "meets"), (0.2, "fails")):  # est. 0.2 and 2.0 vs 0.94
        right = stopped = 0
        for _ in range(200):
            counts = np.zeros(0)
            for _look in range(looks):
                counts = np.r_[counts, rng.poisson(true_rate * hours_per_run, step)]
                v = tls_verdict(
                    counts, np.full(counts.size, hours_per_run), scale, tls, 0.05 / looks
                )
                if v.verdict != "undecided":
                    break
            stopped += v.verdict != "undecided"
            right += v.verdict == truth
        assert stopped == 200
        assert right >= 190


def test_quantiles_match_scipy_stats():
    from scipy import stats

    from deconflict.metrics.verdict import chi2_quantile, t_quantile

    for df in (1, 2, 29, 299):
        for p in (0.9, 0.975, 0.05 / 20):
            assert t_quantile(p, df) == pytest.approx(stats.t.ppf(p, df), rel=1e-10)
    for k in (1, 2, 7, 60, 641):
        for p in (0.05, 0.5, 0.95, 1 - 0.05 / 20):
            assert chi2_quantile(p, k) == pytest.approx(stats.chi2.ppf(p, k), rel=1e-10)

"""Metric formulas on hand-built tables and event logs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from deconflict.metrics import (
    BASES,
    MacModel,
    PMacValue,
    add_rates,
    episode_table,
    estimate_p_mac_given_nmac,
    mean_ci95,
    paper_counts,
    risk_ratio,
    summarize,
)


def events(rows):
    cols = ["episode", "index_a", "index_b", "level", "first_step", "last_step"]
    return pd.DataFrame(rows, columns=cols)


def flights(episode_hours: dict[int, list[float]]) -> pd.DataFrame:
    rows = []
    for ep, hours in episode_hours.items():
        for k, h in enumerate(hours):
            rows.append(
                {
                    "episode": ep,
                    "flight_index": k,
                    "airborne_time_s": h * 3600.0,
                    "paper_airborne_time_s": h * 1800.0,
                    "arrived": True,
                    "collided": False,
                    "ground_delay_s": 10.0 * k,
                    "airborne_delay_s": 0.0,
                    "alerts": k,
                    "commands": 2 * k,
                }
            )
    return pd.DataFrame(rows)


def test_paper_counts_once_per_decision_interval():
    log = events(
        [
            # steps 3..12 with 5-step intervals: intervals 0, 1, 2 -> 3 pair-steps
            (0, 0, 1, "lowc", 3, 12),
            # a second encounter of the same pair in interval 2 is not counted again
            (0, 0, 1, "lowc", 14, 14),
            # another pair, one interval
            (0, 2, 3, "lowc", 20, 21),
            (0, 0, 1, "nmac", 5, 9),
        ]
    )
    counts = paper_counts(log, steps_per_decision=5).set_index(["episode", "level"])["pair_steps"]
    assert counts[(0, "lowc")] == 4
    assert counts[(0, "nmac")] == 1


def test_episode_table_and_rates():
    fl = flights({0: [0.5, 0.5], 1: [1.0, 1.0]})
    log = events(
        [
            (0, 0, 1, "lowc", 0, 9),
            (0, 0, 1, "nmac", 2, 3),
            (0, 0, 1, "mac", 3, 3),
            (1, 0, 1, "lowc", 0, 4),
        ]
    )
    table = episode_table(fl, log, steps_per_decision=5, episodes=2)
    assert table["flight_hours"].tolist() == [1.0, 2.0]
    assert table["lowc_pair_steps"].tolist() == [2, 1]
    assert table["lowc_encounters"].tolist() == [1, 1]
    assert table["mac_encounters"].tolist() == [1, 0]
    assert table["ground_delay_s"].tolist() == [5.0, 5.0]
    assert table["alerts_per_flight"].tolist() == [0.5, 0.5]
    assert table["commands_per_flight"].tolist() == [1.0, 1.0]
    assert table["paper_flight_hours"].tolist() == [0.5, 1.0]
    mac = MacModel((PMacValue(0.01, "encounter", "test"),), risk_ratio_beta=0.5)
    rates = add_rates(table, mac)
    assert rates["lowc_per_fh"].tolist() == [2.0, 0.5]
    assert rates["nmac_per_fh"].tolist() == [1.0, 0.0]
    # E[N_MAC] = P · β · N_NMAC (NMAC encounters on the default basis), per 1e5 flight hours
    assert rates["mac_est_per_100k_fh"].tolist() == pytest.approx([0.01 * 0.5 * 1.0 * 1e5, 0.0])
    # the paper basis: its own hours, sampled counts (none here), the paper's P
    paper = add_rates(table, mac, BASES["paper"])
    assert paper["lowc_per_fh"].tolist() == [0.0, 0.0]
    assert paper["alerts_per_flight"].tolist() == [1.0, 1.0]


def test_p_mac_given_nmac_is_mac_encounters_over_nmac_pair_steps():
    table = pd.DataFrame({"nmac_pair_steps": [10, 30], "mac_encounters": [1, 1]})
    assert estimate_p_mac_given_nmac(table, "interval") == pytest.approx(2 / 40)


def test_mean_ci95_student_t():
    mean, half = mean_ci95(np.array([1.0, 2.0, 3.0, 4.0]))
    assert mean == 2.5
    assert half == pytest.approx(3.182446305 * np.std([1, 2, 3, 4], ddof=1) / 2)
    assert np.isnan(mean_ci95(np.array([5.0]))[1])


def test_risk_ratio():
    assert risk_ratio(20.0, 200.0) == pytest.approx(0.1)
    assert np.isnan(risk_ratio(1.0, 0.0))


def test_summary_refuses_empty_runs():
    empty = episode_table(
        flights({}).reindex(
            columns=[
                "episode",
                "airborne_time_s",
                "paper_airborne_time_s",
                "arrived",
                "collided",
                "commands",
                "ground_delay_s",
                "airborne_delay_s",
                "alerts",
            ]
        ),
        events([]),
        5,
        episodes=0,
    )
    with pytest.raises(ValueError, match="no flights"):
        summarize(empty, MacModel((PMacValue(0.1, "encounter", "test"),)))

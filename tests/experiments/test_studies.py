"""Parsing of study options, the P(MAC|NMAC) estimate and the TLS verdicts, on small tables."""

from __future__ import annotations

import re

import pandas as pd
import pytest

from deconflict.cli.grid import parse_capacities, parse_names
from deconflict.demand.uncertainty import Uncertainty
from deconflict.errors import InputError
from deconflict.experiments.config import RunConfig
from deconflict.experiments.frontier import FrontierStudy
from deconflict.experiments.paper import LEVELS
from deconflict.experiments.reproduce import ReproduceSpec, pmac_studies, reproduction_studies
from deconflict.experiments.studies import (
    COMPARISON_ROWS,
    comparison_configs,
    pmac_estimate,
    sweep_configs,
    tls_capacities,
)
from deconflict.metrics.basis import PAPER_P_MAC_GIVEN_NMAC, TLS_MAC_PER_100K_FH


@pytest.mark.parametrize(
    "text, expected",
    [
        ("1-11", list(range(1, 12))),
        ("2,4,7", [2, 4, 7]),
        ("1-3,7", [1, 2, 3, 7]),
        (" 7 , 1-3 ,2, ", [1, 2, 3, 7]),
        ("4", [4]),
        ("3-3", [3]),
    ],
)
def test_parse_capacities(text, expected):
    assert parse_capacities(text) == expected


@pytest.mark.parametrize(
    "text, message",
    [
        ("5-2", "capacity range '5-2' is empty: write it low-high, e.g. 2-5"),
        ("0-3", "capacity range '0-3': capacities must be >= 1"),
        ("", "capacity range '' names no capacity"),
        (" , ", "names no capacity"),
        ("x", "'x' is not a number or a range like 1-11"),
        ("1-3,abc", "'abc' is not a number"),
        ("1-2-3", "'1-2-3' is not a number"),
    ],
)
def test_parse_capacities_errors(text, message):
    with pytest.raises(InputError) as err:
        parse_capacities(text)
    assert message in str(err.value)


def test_parse_names():
    known = ("none", "rule", "marl")
    assert parse_names("rule, none,rule", known, "tactical method") == ["rule", "none"]
    with pytest.raises(InputError, match="unknown tactical method 'nope': use one of none"):
        parse_names("none,nope", known, "tactical method")
    with pytest.raises(InputError, match="no demand level given"):
        parse_names(" , ", LEVELS, "demand level")


def test_run_config_labels_and_keys():
    assert RunConfig().label == "no intervention"
    assert RunConfig(strategic="milp", capacity=1).label == "DCB C=1"
    assert RunConfig(strategic="milp", capacity=4, tactical="rule").label == "rule+DCB C=4"
    assert RunConfig(strategic="heuristic", capacity=3, tactical="marl").label == (
        "MARL+DCB-heuristic C=3"
    )
    assert RunConfig(tactical="rule", rule_preset="paper").label == "rule (paper)"
    # Trajectory recording does not change the episodes, so not the key either.
    assert RunConfig(record_trajectories=True).key == RunConfig().key
    assert RunConfig(level="low").key != RunConfig().key
    assert RunConfig().columns()["config"] == RunConfig().key


OLD_KEY = (
    "level=high;strategic=milp;capacity=4;tactical=none;detection=forward;"
    "scenario=icm-paper-v1;generator=beta;flights_per_route=10;eta_mode=geometry;model=None;"
    "rule_preset=None;on_mac=remove-both"
)
"""The key of DCB C=4 as stores written before the uncertainty existed hold it."""
NOISE = Uncertainty("normal", 0.0, 15.0, 0.03)


def test_uncertainty_is_in_the_key_only_when_on():
    plain = RunConfig(strategic="milp", capacity=4)
    assert plain.key == OLD_KEY  # old stores (made without uncertainty) stay reusable
    assert RunConfig(strategic="milp", capacity=4, uncertainty=Uncertainty("normal")).key == (
        OLD_KEY  # sd 0: nothing moves, so the same episodes
    )
    variants = [
        NOISE,
        Uncertainty("normal", 0.0, 15.0),
        Uncertainty("uniform", 0.0, 15.0),
        Uncertainty("normal", 0.0, 15.5),
        Uncertainty("normal", 5.0, 15.0),
        Uncertainty(speed_factor_sd=0.03),
        Uncertainty(speed_factor_sd=0.031),
    ]
    keys = {RunConfig(strategic="milp", capacity=4, uncertainty=u).key for u in variants}
    assert len(keys) == len(variants) and OLD_KEY not in keys
    noisy = RunConfig(strategic="milp", capacity=4, uncertainty=NOISE)
    # the episode rows keep their columns (one shared episodes.csv), the key tells them apart
    assert noisy.columns().keys() == plain.columns().keys()
    assert noisy.columns()["config"] == noisy.key
    assert noisy.experiment(runs=1, seed=0).uncertainty == NOISE


def test_strategic_options_are_in_the_key_only_when_given_and_reach_the_planner():
    assert RunConfig(strategic="milp", capacity=4, strategic_options=()).key == OLD_KEY
    both = (("time_limit_s", 5.0), ("min_spacing_s", 15.0))
    a = RunConfig(strategic="milp", capacity=4, strategic_options=both)
    b = RunConfig(strategic="milp", capacity=4, strategic_options=both[::-1])
    assert a.key == b.key == OLD_KEY + ";strategic.min_spacing_s=15.0;strategic.time_limit_s=5.0"
    assert a.columns().keys() == RunConfig().columns().keys()  # one shared episodes.csv
    assert a.label == "DCB C=4 min_spacing_s=15.0 time_limit_s=5.0"
    free = (("min_distance_m", 150.0),)
    rule = RunConfig(strategic="conflict-free-online", tactical="rule", strategic_options=free)
    assert rule.label == "rule+conflict-free-online min_distance_m=150.0"
    assert RunConfig(strategic="milp", capacity=4, tactical="rule").label == "rule+DCB C=4"
    options = a.experiment(runs=1, seed=0).strategic
    assert (options.capacity, options.min_spacing_s, options.time_limit_s) == (4, 15.0, 5.0)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ((("quantile", 0.9),), "unknown strategic option 'quantile'"),
        ((("capacity", 3),), "give it as RunConfig.capacity"),
        ((("min_spacing_s", 1.0), ("min_spacing_s", 2.0)), "name a field twice"),
        ((("min_distance_m", 150.0),), "--min-distance does nothing with --strategic milp"),
        ((("min_spacing_s", -1.0),), "min_spacing_s (--min-spacing) must be"),
    ],
)
def test_bad_strategic_options_are_refused_naming_them(options, message):
    with pytest.raises(InputError, match=re.escape(message)):
        RunConfig(strategic="milp", capacity=4, strategic_options=options)


def test_every_study_of_a_reproduction_flies_its_uncertainty(tmp_path):
    spec = ReproduceSpec(uncertainty=NOISE)
    studies = [s for _, s, _ in [*pmac_studies(spec), *reproduction_studies(spec, tmp_path)]]
    configs = []
    for study in studies:
        if isinstance(study, FrontierStudy):  # flies without uncertainty and with it, by design
            assert study.uncertainties == (Uncertainty(), NOISE)
            configs += [p.config for p in study.points() if p.config.uncertainty.active]
        elif hasattr(study, "configs"):
            configs += study.configs if isinstance(study.configs, tuple) else study.configs()
        else:
            assert study.uncertainty == NOISE, study.name
    assert len(configs) > 50
    assert {c.uncertainty for c in configs} == {NOISE}


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"level": "extreme"}, "unknown demand level 'extreme'"),
        ({"strategic": "oracle"}, "unknown strategic method 'oracle'"),
        ({"tactical": "nope"}, "unknown tactical method 'nope'"),
        ({"capacity": 3}, "--capacity does nothing with --strategic separation"),
        (
            {"strategic": "milp", "capacity": 0},
            r"capacity \(--capacity, flights per window\) must be >= 1",
        ),
        ({"detection": "psychic"}, "unknown detection mode 'psychic'"),
    ],
)
def test_run_config_rejects_bad_fields(fields, message):
    with pytest.raises(InputError, match=message):
        RunConfig(**fields)


def test_studies_share_configurations():
    sweep = {c.key for c in sweep_configs([1, 4, 7], ["none", "rule", "marl"])}
    comparison = comparison_configs(("high",))
    assert [c.label for c in comparison] == [m for m, _ in COMPARISON_ROWS]
    shared = [c.label for c in comparison if c.key in sweep]
    assert shared == ["DCB C=1", "rule+DCB C=4", "MARL+DCB C=7"]
    assert len(comparison_configs()) == 6 * len(LEVELS)


def test_pmac_estimate_pools_runs_and_brackets_the_value():
    counts = [100, 50, 400, 200, 0, 150]
    episodes = pd.DataFrame(
        {
            "mac_encounters": [1, 0, 3, 2, 0, 1],
            "nmac_encounters": [4, 1, 9, 5, 0, 3],
            "nmac_pair_steps": counts,
            "nmac_samples_1s": [4 * c for c in counts],
            "nmac_samples": counts,
        }
    )
    est = pmac_estimate(episodes, seed=0, resamples=500)
    assert est["p_mac_given_nmac"] == pytest.approx(7 / 22)  # per encounter, the default
    assert est["bases"]["interval"]["p_mac_given_nmac"] == pytest.approx(7 / 900)
    assert est["mac_encounters"] == 7 and est["runs"] == 6
    assert est["ci95_low"] <= est["p_mac_given_nmac"] <= est["ci95_high"]
    assert est["ratio_to_paper"] == pytest.approx(7 / 3600 / PAPER_P_MAC_GIVEN_NMAC)
    assert pmac_estimate(episodes, seed=0, resamples=500) == est  # seeded bootstrap
    with pytest.raises(InputError, match="no NMAC"):
        pmac_estimate(episodes.assign(nmac_encounters=0))


def test_tls_capacities():
    tls = TLS_MAC_PER_100K_FH
    summary = pd.DataFrame(
        {
            "tactical": ["rule"] * 3 + ["marl"] * 3 + ["none"] * 2,
            "capacity": [3, 1, 2, 1, 2, 3, 1, 2],
            "tls_verdict": [
                "meets",
                "meets",
                "fails",
                "meets",
                "meets",
                "undecided",
                "fails",
                "fails",
            ],
            "ground_delay_s": [30.0, 100.0, 50.0, 100.0, 50.0, 30.0, 100.0, 50.0],
        }
    )
    out = tls_capacities(summary, tls).set_index("tactical")
    assert out.loc["rule", "largest_capacity_meeting_tls"] == 3
    assert not out.loc["rule", "all_smaller_meet_tls"]  # C=2 does not
    assert out.loc["rule", "ground_delay_s_at_that_capacity"] == 30.0
    assert out.loc["marl", "largest_capacity_meeting_tls"] == 2
    assert out.loc["marl", "all_smaller_meet_tls"]
    assert out.loc["marl", "ground_delay_s_at_that_capacity"] == 50.0
    assert out.loc["marl", "paper_largest_capacity"] == 7
    assert out.loc["rule", "paper_largest_capacity"] == 4
    none = out.loc["none"]
    assert pd.isna(none["largest_capacity_meeting_tls"])
    assert not none["all_smaller_meet_tls"]
    assert pd.isna(none["ground_delay_s_at_that_capacity"])


def test_a_speed_curves_folder_owns_every_recording():
    from deconflict.experiments.rundir import StudyFolder
    from deconflict.experiments.speed import SPEED_METHODS

    assert {name for name, _ in SPEED_METHODS} <= set(StudyFolder.run_dirs)

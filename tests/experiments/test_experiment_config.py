"""The experiment configuration: one nested, frozen description of a run, read from and written to
TOML, the only builder of a Monte Carlo spec, and what `deconflict run` replays."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from deconflict.demand.uncertainty import Uncertainty
from deconflict.errors import InputError
from deconflict.experiments.config import RunConfig
from deconflict.experiments.experiment import (
    STRATEGIC_METHODS,
    TACTICAL_METHOD_NAMES,
    DemandConfig,
    ExperimentConfig,
    MetricsConfig,
    SimConfig,
    StrategicOptions,
    TacticalOptions,
)
from tests.cli_helpers import run_cli

CONFIGS = [
    ExperimentConfig(),
    ExperimentConfig(
        demand=DemandConfig(interval_s=45.0, generator="poisson", flights_per_route=4),
        strategic_method="milp",
        strategic=StrategicOptions(capacity=4, time_limit_s=5.0, resource_capacity={"N_1": 3}),
        tactical_method="rule",
        tactical=TacticalOptions(preset="paper", d_ls_m=800.0, d_hs_m=1200.0),
        sim=SimConfig(decision_interval_s=10.0, on_mac="remove-follower"),
        metrics=MetricsConfig(basis="paper", p_mac="paper", beta=0.01),
        uncertainty=Uncertainty("uniform", 5.0, 15.0, 0.03),
        runs="auto",
        max_runs=90,
        auto_step=30,
        seed=7,
        batch_size=16,
    ),
]


@pytest.mark.parametrize("cfg", CONFIGS)
def test_toml_round_trip_gives_an_equal_configuration(cfg, tmp_path):
    path = tmp_path / "experiment.toml"
    cfg.save(path)
    assert ExperimentConfig.from_toml(path) == cfg


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"sed": 1}, "unknown key 'sed'"),
        ({"strategic": {"capcity": 7}}, "unknown key 'capcity' in [strategic]"),
        ({"sim": {"dt": 1.0}}, "unknown key 'dt' in [sim]"),
        (
            {"strategic": {"method": "milp", "capacity": "7"}},
            "[strategic] capacity must be an integer",
        ),
        ({"sim": {"dt_s": True}}, "[sim] dt_s must be a number"),
        ({"seed": 1.5}, "seed must be an integer"),
        ({"demand": "high"}, "[demand] must be a table"),
        ({"strategic": {"capacity": 7}}, "--capacity does nothing"),
        ({"tactical": {"method": "rule", "model": "x.pt"}}, "--model is for --tactical marl"),
        ({"runs": "auto"}, "needs a cap"),
        ({"runs": 0}, "--runs must be >= 1"),
        ({"metrics": {"basis": "mine"}}, "unknown basis 'mine'"),
        ({"tactical": {"method": "ppo"}}, "unknown tactical method 'ppo'"),
        ({"demand": {"generator": "gravity"}}, "unknown demand generator 'gravity'"),
        ({"demand": {"generator": "od", "files": ["a.csv"]}}, "give one or the other"),
    ],
)
def test_bad_configuration_is_an_error_naming_the_key(data, message):
    with pytest.raises(InputError) as err:
        ExperimentConfig.from_dict(data, source="exp.toml")
    assert message in str(err.value)
    assert err.value.source == "exp.toml"


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("runs = [", encoding="utf-8")
    with pytest.raises(InputError, match="not valid TOML"):
        ExperimentConfig.from_toml(bad)
    with pytest.raises(InputError, match="does not exist"):
        ExperimentConfig.from_toml(tmp_path / "none.toml")


def test_method_names_are_the_registries():
    from deconflict.methods import TACTICAL_METHODS
    from deconflict.strategic.registry import PLANNERS

    assert set(STRATEGIC_METHODS) == set(PLANNERS)
    assert set(TACTICAL_METHOD_NAMES) == set(TACTICAL_METHODS)


def test_run_config_builds_through_the_experiment_configuration():
    config = RunConfig(level="low", strategic="milp", capacity=4, tactical="rule")
    spec = config.spec(runs=3, seed=5, first_run=2)
    assert (spec.runs, spec.seed, spec.first_run) == (3, 5, 2)
    assert spec.demand.interval_s == 120.0
    with pytest.raises(InputError, match="--capacity does nothing"):
        RunConfig(capacity=4)


def test_relative_paths_are_relative_to_the_experiment_file(tmp_path, capsys):
    folder = tmp_path / "study"
    folder.mkdir()
    res = run_cli(["demand", "--out", str(folder / "day.csv")], capsys)
    assert res.code == 0, res.err
    (folder / "exp.toml").write_text('runs = 2\n[demand]\nfiles = ["day.csv"]\n', encoding="utf-8")
    cfg = ExperimentConfig.from_toml(folder / "exp.toml")
    assert cfg.demand.files == (str(folder / "day.csv"),)


def test_simulate_writes_the_file_that_run_replays(tmp_path, capsys):
    first = tmp_path / "first"
    res = run_cli(
        [
            "simulate",
            "--runs",
            "3",
            "--seed",
            "4",
            "--strategic",
            "heuristic",
            "--capacity",
            "5",
            "--tactical",
            "rule",
            "--json",
            "--out",
            str(first),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    cfg = ExperimentConfig.from_toml(first / "experiment.toml")
    assert (cfg.runs, cfg.seed, cfg.strategic.capacity, cfg.tactical_method) == (3, 4, 5, "rule")
    again = tmp_path / "again"
    res = run_cli(["run", str(first / "experiment.toml"), "--json", "--out", str(again)], capsys)
    assert res.code == 0, res.err
    for table in ("flights.csv", "episodes.csv", "events.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(first / table), pd.read_csv(again / table))
    a = json.loads((first / "config.json").read_text())
    b = json.loads((again / "config.json").read_text())
    assert a == b
    res = run_cli(["run", str(tmp_path / "missing.toml")], capsys)
    assert res.code == 2 and "does not exist" in res.err


def test_model_without_marl_is_an_error(capsys, tmp_path):
    res = run_cli(
        [
            "simulate",
            "--runs",
            "1",
            "--tactical",
            "rule",
            "--model",
            "marl-c10",
            "--out",
            str(tmp_path / "x"),
        ],
        capsys,
    )
    assert res.code == 2 and "--model is for --tactical marl" in res.err


def test_run_is_in_the_help(capsys):
    res = run_cli(["--help"], capsys)
    assert res.code == 0 and " run " in res.out


def test_od_generator_draws_each_run_a_day_of_the_scenario_demand_model():
    from deconflict.airspace.scenarios import demand_model_path
    from deconflict.demand.od import load_od_demand

    cfg = ExperimentConfig(scenario="dfw-city-v1", demand=DemandConfig(generator="od"), runs=2)
    spec = cfg.build()
    model = load_od_demand(demand_model_path("dfw-city-v1"))
    days = [spec.demand.draw(spec.network, np.random.default_rng(k)) for k in (0, 1)]
    for day in days:  # the matrix's exact count, on the scenario's routes, inside its period
        assert len(day) == model.total > 2000
        assert (
            day.scheduled_departure_s.min() >= 0
            and day.scheduled_departure_s.max() < model.duration_s
        )
        assert set(day.route) <= set(range(len(spec.network.routes)))
    assert not np.array_equal(
        days[0].scheduled_departure_s, days[1].scheduled_departure_s
    )  # each run its own day
    with pytest.raises(InputError, match="has no <name>.demand.toml"):
        ExperimentConfig(demand=DemandConfig(generator="od")).build()  # icm-paper-v1 has none


def test_generator_names_are_the_schedule_generators_and_od():
    from deconflict.demand.levels import GENERATOR_NAMES
    from deconflict.demand.schedule import GENERATORS

    assert (*GENERATORS, "od") == GENERATOR_NAMES

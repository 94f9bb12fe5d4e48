"""ETA uncertainty: the sampler's moments, its own random stream, and the simulate options."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from deconflict.demand.uncertainty import Uncertainty, parse_departure_error
from deconflict.errors import InputError
from deconflict.experiments.experiment import ExperimentConfig
from tests.cli_helpers import run_cli


@pytest.mark.parametrize(
    ("dist", "mean", "sd"),
    [("normal", 0.0, 15.0), ("uniform", 5.0, 15.0), ("lognormal", 30.0, 20.0)],
)
def test_departure_errors_have_the_stated_mean_and_sd(dist, mean, sd):
    errors = Uncertainty(dist, mean, sd).departure_errors(np.random.default_rng(1), 400_000)
    assert errors.mean() == pytest.approx(mean, abs=0.1)
    assert errors.std() == pytest.approx(sd, rel=0.01)
    if dist == "lognormal":
        assert errors.min() > 0  # a delay
    if dist == "uniform":
        assert errors.max() - errors.min() == pytest.approx(sd * math.sqrt(12), rel=1e-3)


def test_speed_factors_have_the_stated_spread():
    f = Uncertainty(speed_factor_sd=0.03).speed_factors(np.random.default_rng(2), 400_000)
    assert f.mean() == pytest.approx(1.0, abs=1e-3) and f.std() == pytest.approx(0.03, rel=0.01)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (None, ("none", 0.0, 0.0)),
        ("normal:15", ("normal", 0.0, 15.0)),
        ("uniform:10:5", ("uniform", 10.0, 5.0)),
        ("lognormal:30", ("lognormal", 30.0, 30.0)),
    ],
)
def test_departure_error_text(text, expected):
    assert parse_departure_error(text) == expected


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"departure": "gauss"}, "unknown departure-error distribution"),
        ({"departure": "normal", "departure_sd_s": -1.0}, "must be >= 0"),
        ({"departure": "normal", "departure_sd_s": math.inf}, "must be finite"),
        ({"departure": "lognormal", "departure_sd_s": 5.0}, "mean must be > 0"),
        ({"speed_factor_sd": 0.9}, r"speed_factor_sd \(--speed-factor-sd\) must be in"),
        ({"speed_factor_sd": math.nan}, r"speed_factor_sd \(--speed-factor-sd\) must be in"),
    ],
)
def test_bad_uncertainty_is_an_input_error(kwargs, message):
    with pytest.raises(InputError, match=message):
        Uncertainty(**kwargs)


def simulate(tmp_path, capsys, name, *extra):
    out = tmp_path / name
    res = run_cli(
        ["simulate", "--runs", "6", "--seed", "3", "--json", "--out", str(out), *extra], capsys
    )
    assert res.code == 0, res.err
    return json.loads(res.out), out


def test_uncertainty_moves_departures_and_speeds_but_not_the_demand(tmp_path, capsys):
    _, plain = simulate(tmp_path, capsys, "plain")
    args = ("--departure-error", "lognormal:30:10", "--speed-factor-sd", "0.03")
    _, noisy = simulate(tmp_path, capsys, "noisy", *args)
    a, b = pd.read_csv(plain / "flights.csv"), pd.read_csv(noisy / "flights.csv")
    assert list(a["flight_id"]) == list(b["flight_id"])
    assert (a["scheduled_departure_s"] == b["scheduled_departure_s"]).all()  # same demand
    late = b["release_s"] - a["release_s"]
    assert (late > 0).all() and late.mean() == pytest.approx(30.0, abs=6.0)
    # recorded, and the same seed gives the same errors whatever the batch size
    config = json.loads((noisy / "config.json").read_text())
    assert config["uncertainty"]["departure"] == "lognormal"
    assert ExperimentConfig.from_toml(noisy / "experiment.toml").uncertainty.speed_factor_sd == 0.03
    _, again = simulate(tmp_path, capsys, "again", *args, "--batch-size", "2")
    pd.testing.assert_frame_equal(b, pd.read_csv(again / "flights.csv"))


def test_bad_departure_error_option_exits_2(tmp_path, capsys):
    res = run_cli(
        ["simulate", "--runs", "1", "--departure-error", "normal", "--out", str(tmp_path / "x")],
        capsys,
    )
    assert res.code == 2 and "DIST:SD" in res.err

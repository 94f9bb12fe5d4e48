"""``deconflict eta-model`` and robust plans from the command line: learn, save, plot, use, and
refuse a model from another network, tactical method or uncertainty (exit 2, both named)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from deconflict.airspace import load_scenario
from deconflict.strategic.eta_model import EtaModel, network_hash
from tests.cli_helpers import run_cli

NOISE = ["--departure-error", "normal:15", "--speed-factor-sd", "0.03"]
SMALL = ["--flights-per-route", "3", "--runs", "2"]


def _model(path, tactical="none", sd=15.0, network=None):
    net = network or load_scenario("icm-paper-v1")
    prov = {
        "network": net.name,
        "network_hash": network_hash(net),
        "tactical": tactical,
        "uncertainty": {
            "departure": "normal",
            "departure_mean_s": 0.0,
            "departure_sd_s": sd,
            "speed_factor_sd": 0.03,
        },
    }
    rng = np.random.default_rng(0)
    EtaModel.fit(rng.uniform(0, 300, 5000), rng.normal(0, sd, 5000), prov).save(path)
    return path


def test_eta_model_learns_saves_and_plots(tmp_path, capsys):
    out = tmp_path / "m.json"
    args = ["eta-model", *SMALL, *NOISE, "--seed", "5", "--robust-quantile", "0.9"]
    r = run_cli([*args, "--out", str(out)], capsys)
    assert r.code == 0, r.err
    assert out.with_suffix(".png").stat().st_size > 0
    model = EtaModel.load(out)
    p = model.provenance
    assert (p["network"], p["tactical"], p["runs"], p["seed"]) == ("icm-paper-v1", "none", 2, 5)
    assert p["uncertainty"]["departure_sd_s"] == 15.0
    assert p["strategic"]["method"] == "conflict-free-online"
    assert sum(model.samples) > 0
    assert "buffer q=0.9 " in r.out


def test_a_robust_simulate_saves_its_model_with_the_run(tmp_path, capsys):
    model = _model(tmp_path / "m.json")
    base = ["simulate", "--strategic", "conflict-free-online", "--min-distance", "150", *SMALL]
    robust = [*base, *NOISE, "--eta-model", str(model), "--robust-quantile", "0.9", "--json"]
    r = run_cli([*robust, "--out", str(tmp_path / "run")], capsys)
    assert r.code == 0, r.err
    assert json.loads((tmp_path / "run" / "eta-model.json").read_text()) == json.loads(
        model.read_text()
    )
    nominal = run_cli([*base, *NOISE, "--json", "--out", str(tmp_path / "nominal")], capsys)
    assert json.loads(r.out)["ground_delay_s"] > json.loads(nominal.out)["ground_delay_s"]


@pytest.mark.parametrize(
    "extra, named",
    [
        (["--tactical", "rule"], ["tactical method 'none'", "uses 'rule'"]),
        (
            ["--departure-error", "normal:30", "--speed-factor-sd", "0.03"],
            ["normal(0, 15 s)", "normal(0, 30 s)"],
        ),
        (["--scenario", "{other}"], ["network 'icm-paper-v1'", "flies 'other'"]),
    ],
)
def test_a_model_for_another_run_exits_2_naming_both(extra, named, tmp_path, capsys):
    model = _model(tmp_path / "m.json")
    other = tmp_path / "other.toml"
    r = run_cli(["scenario", "export", "icm-paper-v1", "--out", str(other)], capsys)
    assert r.code == 0, r.err
    other.write_text(other.read_text().replace('name = "icm-paper-v1"', 'name = "other"'))
    args = [a.replace("{other}", str(other)) for a in extra]
    noise = [] if "--departure-error" in extra else NOISE
    r = run_cli(
        [
            "simulate",
            "--strategic",
            "conflict-free-online",
            *noise,
            *args,
            "--eta-model",
            str(model),
            "--out",
            str(tmp_path / "run"),
            *SMALL,
        ],
        capsys,
    )
    assert r.code == 2, r.err
    text = " ".join(r.err.split())
    for part in named:
        assert part in text
    assert "Traceback" not in r.err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    "args, named",
    [
        (["--robust-quantile", "1"], "--robust-quantile"),
        (["--robust-quantile", "0"], "--robust-quantile"),
        (["--robust-quantile", "nan"], "--robust-quantile"),
        (["--robust-quantile", "0.9"], "--eta-model"),  # without a model
        (["--strategic", "heuristic", "--min-spacing", "30", "--eta-model", "{m}"], "--eta-model"),
        (["--eta-model", "{tmp}/missing.json"], "missing.json"),
    ],
)
def test_bad_robust_options_exit_2_naming_them(args, named, tmp_path, capsys):
    model = _model(tmp_path / "m.json")
    args = [a.replace("{m}", str(model)).replace("{tmp}", str(tmp_path)) for a in args]
    strategic = [] if "--strategic" in args else ["--strategic", "conflict-free-online"]
    r = run_cli(["simulate", *strategic, *args, "--out", str(tmp_path / "run")], capsys)
    assert r.code == 2
    assert named in " ".join(r.err.split())


@pytest.mark.parametrize(
    "args, named",
    [
        (["--departure-error", "normal:-5"], "--departure-error"),
        (["--departure-error", "normal:nan"], "--departure-error"),
        (["--speed-factor-sd", "-0.1"], "--speed-factor-sd"),
        (["--speed-factor-sd", "inf"], "--speed-factor-sd"),
        (["--robust-quantile", "1.5"], "--robust-quantile"),
        (["--runs", "0"], "--runs"),
        (["--bin", "0"], "--bin"),
        (["--out", "{tmp}/m.txt"], "--out"),
    ],
)
def test_eta_model_refuses_bad_input(args, named, tmp_path, capsys):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    r = run_cli(["eta-model", *args], capsys)
    assert r.code == 2
    assert named in " ".join(r.err.split())

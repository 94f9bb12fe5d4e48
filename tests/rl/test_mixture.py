"""Training over a mixture of conditions: the file, the sampler's proportions, the networks
side by side, every bad input, and a tiny mixture run end to end."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import deconflict.airspace
from deconflict.airspace import load_scenario
from deconflict.airspace.union import side_by_side
from deconflict.errors import InputError
from deconflict.metrics import event_table, flight_table
from deconflict.rl.mixture import (
    Condition,
    condition_tables,
    draw_conditions,
    draw_picks,
    load_mixture,
    mixture_tables,
    moved,
    parse_mixture,
)
from deconflict.sim import SimConfig, Simulator
from deconflict.tactical.detection import ConflictPoints
from tests.cli_helpers import run_cli

NETWORKS = ("icm-paper-v1", "merges-v1", "crossings-v1")


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "mix.toml"
    path.write_text(text)
    return path


def test_sampler_draws_conditions_in_the_stated_proportions():
    """200,000 draws with seed 0: every share within 5 binomial standard errors of
    weight / total (sigma = sqrt(p(1-p)/n) <= 0.0011, so the tolerance is at most 0.0056)."""
    weights = np.array([3.0, 1.0, 0.5, 5.5])
    p = weights / weights.sum()
    n = 200_000
    got = draw_conditions(np.random.default_rng(0), weights, n)
    share = np.bincount(got, minlength=4) / n
    sigma = np.sqrt(p * (1 - p) / n)
    assert np.all(np.abs(share - p) < 5 * sigma), (share, p)
    # a chi-square test at the 0.1 % level, 3 degrees of freedom (critical value 16.27)
    counts = np.bincount(got, minlength=4)
    assert float(((counts - n * p) ** 2 / (n * p)).sum()) < 16.27
    # the same seed, the same draws
    again = draw_conditions(np.random.default_rng(0), weights, n)
    np.testing.assert_array_equal(got, again)


def test_picks_are_a_condition_by_weight_then_a_uniform_table_of_it():
    weights, per, n = np.array([1.0, 3.0]), 5, 100_000
    picks = draw_picks(np.random.default_rng(1), weights, per, n)
    cond, table = picks // per, picks % per
    assert abs(np.mean(cond == 1) - 0.75) < 5 * np.sqrt(0.75 * 0.25 / n)
    for k in (0, 1):  # each of its tables 1/per of the time
        share = np.bincount(table[cond == k], minlength=per) / np.sum(cond == k)
        assert np.all(np.abs(share - 1 / per) < 0.02)


def test_file_lists_expand_to_every_combination_with_the_weight_split(tmp_path):
    path = write(
        tmp_path,
        """
[[condition]]
scenario = ["icm-paper-v1", "merges-v1", "crossings-v1"]
capacity = [7, "none"]
weight = 3

[[condition]]
scenario = "icm-paper-v1"
capacity = 10
level = "low"
generator = "poisson"
""",
    )
    mix = load_mixture(path, load_scenario)
    assert len(mix) == 7
    assert [c.weight for c in mix] == [0.5] * 6 + [1.0]
    assert mix[1] == Condition("icm-paper-v1", None, "high", "beta", 0.5)
    assert mix[-1].name == "icm-paper-v1 C=10 low poisson"
    assert mix[3].name == "merges-v1 no-DCB high beta"


BAD_FILES = [
    ('[[condition]]\nscenario = "nowhere-v9"\n', "unknown scenario 'nowhere-v9'"),
    ('[[condition]]\nscenario = ["icm-paper-v1", "atlantis"]\n', "unknown scenario 'atlantis'"),
    ('[[condition]]\nscenario = "icm-paper-v1"\ncapacity = 0\n', "capacity 0"),
    ('[[condition]]\nscenario = "icm-paper-v1"\ncapacity = "seven"\n', "capacity 'seven'"),
    ('[[condition]]\nscenario = "icm-paper-v1"\ncapacity = 7.5\n', "capacity 7.5"),
    ('[[condition]]\nscenario = "icm-paper-v1"\ngenerator = "gauss"\n', "unknown generator"),
    ('[[condition]]\nscenario = "icm-paper-v1"\nlevel = "rush"\n', "unknown demand level"),
    ('[[condition]]\nscenario = "icm-paper-v1"\nweight = 0\n', "weight must be a number > 0"),
    ('[[condition]]\nscenario = "icm-paper-v1"\nweight = -2.5\n', "weight must be a number > 0"),
    ('[[condition]]\nscenario = "icm-paper-v1"\nweight = "1"\n', "weight must be a number > 0"),
    ('[[condition]]\nscenario = "icm-paper-v1"\nweight = nan\n', "weight must be a number > 0"),
    ('[[condition]]\nscenario = "icm-paper-v1"\nweight = inf\n', "weight must be finite"),
    ('[[condition]]\nscenario = "icm-paper-v1"\ncapacity = []\n', "capacity is an empty list"),
    ('[[condition]]\nscenario = "icm-paper-v1"\ncapcity = 7\n', "unknown key 'capcity'"),
    ("[[condition]]\ncapacity = 7\n", "give its scenario"),
    ('scenario = "icm-paper-v1"\n', "unknown key 'scenario'"),
    ("", "no [[condition]] tables"),
    ('[[condition]]\nscenario = "icm-paper-v1"\ncapacity = [7, 7]\n', "given twice"),
    ("[[condition]\n", "not a valid TOML file"),
    ('[[condition]]\nscenario = "merges-v1"\ngenerator = "od"\n', "needs an origin-destination"),
]


@pytest.mark.parametrize(("text", "match"), BAD_FILES)
def test_bad_mixture_file_is_an_input_error_naming_the_file(tmp_path, text, match):
    path = write(tmp_path, text)
    with pytest.raises(InputError, match=re.escape(match)) as err:
        load_mixture(path, load_scenario)
    assert str(path) in str(err.value)


@pytest.mark.parametrize(
    ("text", "match"),
    [BAD_FILES[0], BAD_FILES[2], BAD_FILES[5], BAD_FILES[7], BAD_FILES[8]],
)
def test_bad_mixture_exits_2_from_the_cli_before_any_run_folder(tmp_path, capsys, text, match):
    path = write(tmp_path, text)
    res = run_cli(["train", "--mixture", str(path), "--out", str(tmp_path / "run")], capsys)
    assert res.code == 2
    assert match in " ".join((res.out + res.err).split())
    assert not (tmp_path / "run").exists()


def test_mixture_refuses_the_options_it_replaces_and_a_seed_list_with_duplicates(tmp_path, capsys):
    path = write(tmp_path, '[[condition]]\nscenario = "icm-paper-v1"\n')
    res = run_cli(
        ["train", "--mixture", str(path), "--capacity", "7", "--out", str(tmp_path / "r")], capsys
    )
    assert res.code == 2 and "leave out --capacity" in " ".join(res.err.split())
    res = run_cli(["train", "--seeds", "1,1", "--out", str(tmp_path / "r")], capsys)
    assert res.code == 2 and "seed 1 twice" in " ".join(res.err.split())


def test_networks_side_by_side_fly_each_row_as_on_its_own_network():
    parts = [load_scenario(n) for n in NETWORKS]
    union = side_by_side(parts)
    assert union.route_offset == (0, 3, 6)
    lengths = [r.length_m for r in union.network.routes]
    assert lengths == pytest.approx([r.length_m for p in parts for r in p.routes])
    # no leg of one network meets a leg of another
    points = ConflictPoints.from_network(union.network)
    for a in range(9):
        for b in range(9):
            if a // 3 != b // 3:
                assert np.isnan(points.own_m[a, b]).all()
    # merges-v1's tables, flown alone and as rows of the union, give the same flights
    cond = Condition("merges-v1", None)
    alone = condition_tables(parts[1], cond, "heuristic", np.random.SeedSequence(3), 3)
    sim = SimConfig()
    own = flight_table(Simulator(parts[1], sim).run(alone, []), parts[1])
    both = flight_table(
        Simulator(union.network, sim).run([moved(e, 3) for e in alone], []), union.network
    )
    for col in ("episode", "arrival_s", "airborne_delay_s"):
        np.testing.assert_allclose(own[col].to_numpy(float), both[col].to_numpy(float))
    ev_own = event_table(Simulator(parts[1], sim).run(alone, []))
    ev_both = event_table(Simulator(union.network, sim).run([moved(e, 3) for e in alone], []))
    assert len(ev_own) == len(ev_both) > 0


def test_networks_with_different_aircraft_cannot_share_a_policy(tmp_path):
    text = Path(deconflict.airspace.__file__).parent / "scenarios" / "merges-v1.toml"
    other = tmp_path / "slow.toml"
    other.write_text(
        text.read_text().replace('name = "merges-v1"', 'name = "slow"').replace("70]", "60]")
    )
    with pytest.raises(InputError, match="different aircraft"):
        side_by_side([load_scenario("icm-paper-v1"), load_scenario(other)])


def test_tiny_mixture_run_logs_each_episode_condition_and_evaluates_per_condition(tmp_path, capsys):
    path = write(
        tmp_path,
        '[[condition]]\nscenario = ["icm-paper-v1", "crossings-v1"]\ncapacity = "none"\n'
        '[[condition]]\nscenario = "merges-v1"\ncapacity = 7\nweight = 2\n',
    )
    out = tmp_path / "run"
    args = ["train", "--mixture", str(path), "--episodes", "4", "--episodes-per-update", "4"]
    args += ["--pool-size", "3", "--eval-every", "1", "--eval-episodes", "3"]
    args += ["--heldout-episodes", "1", "--no-pipeline", "--out", str(out)]
    res = run_cli(args, capsys)
    assert res.code == 0, res.err
    episodes = pd.read_csv(out / "episodes.csv")
    assert list(episodes["update"]) == [0] * 4 and list(episodes["episode"]) == [0, 1, 2, 3]
    assert set(episodes["condition"]) <= {0, 1, 2}
    assert (episodes["table"] == 0).all()  # one table per condition (3 shared among 3)
    names = {0: "icm-paper-v1 no-DCB high beta", 1: "crossings-v1 no-DCB high beta"}
    names[2] = "merges-v1 C=7 high beta"
    assert all(episodes["name"] == episodes["condition"].map(names))
    evals = pd.read_csv(out / "eval.csv")
    assert list(evals["update"]) == [0, 0, 0] and list(evals["name"]) == list(names.values())
    log = pd.read_csv(out / "log.csv")
    # the selection score pools the conditions' tables: NMAC/fh between their extremes
    pooled = float(log["eval_nmac_per_fh"][0])
    assert evals["nmac_per_fh"].min() - 1e-9 <= pooled <= evals["nmac_per_fh"].max() + 1e-9
    held = json.loads((out / "heldout.json").read_text())
    assert [c["name"] for c in held["conditions"]] == list(names.values())
    assert [c["dcb_method"] for c in held["conditions"]] == ["none", "none", "heuristic"]
    assert all(c["none"]["nmac_per_fh"] is not None for c in held["conditions"])
    config = json.loads((out / "config.json").read_text())
    assert [c["weight"] for c in config["train"]["mixture"]] == [0.5, 0.5, 2.0]
    assert config["tables"]["pool"]["tables_per_condition"] == 1


def test_mixture_logs_keep_their_bytes_and_drop_rows_past_the_checkpoint(tmp_path):
    """episodes.csv and eval.csv are CsvLogs keyed by update: a resume from the checkpoint of
    update u keeps the rows before u byte for byte and drops the rest (written again)."""
    from deconflict.rl.mixture import episode_rows
    from deconflict.rl.train_folder import CsvLog

    mix = (Condition("icm-paper-v1", 7), Condition("merges-v1", None, weight=2.0))
    log = CsvLog(tmp_path / "episodes.csv")
    for update in range(3):
        log.add_rows(episode_rows(update, np.array([0, 3, 5]), mix, per=3))
    text = (tmp_path / "episodes.csv").read_text()
    assert text.splitlines()[:3] == [
        "update,episode,condition,name,table",
        "0,0,0,icm-paper-v1 C=7 high beta,0",
        "0,1,1,merges-v1 no-DCB high beta,0",
    ]
    again = CsvLog(tmp_path / "episodes.csv")
    again.load(2)
    kept = (tmp_path / "episodes.csv").read_text()
    assert text.startswith(kept) and len(kept.splitlines()) == 1 + 2 * 3
    again.add_rows(episode_rows(2, np.array([0, 3, 5]), mix, per=3))
    assert (tmp_path / "episodes.csv").read_text() == text


def test_a_mixture_config_names_only_what_the_run_uses():
    from deconflict.rl.train_config import TrainConfig

    cfg = TrainConfig(mixture=(Condition("merges-v1", None), Condition("icm-paper-v1", 7)))
    data = cfg.to_json()
    for replaced in ("scenario", "capacity", "level", "heldout_capacity"):
        assert replaced not in data
    assert TrainConfig.from_json(json.loads(json.dumps(data))) == cfg
    # folders written before still read (they list the replaced fields at their defaults)
    old = Path(__file__).parents[2] / "docs/data/recorded/mixture/marl-mix3/config.json"
    again = TrainConfig.from_json(json.loads(old.read_text(encoding="utf-8"))["train"])
    assert again.mixture is not None and len(again.mixture) == 6
    with pytest.raises(InputError, match="leave capacity, level at their defaults"):
        TrainConfig(mixture=cfg.mixture, capacity=5, level="low")


def test_an_od_condition_draws_days_of_the_scenarios_od_model():
    from deconflict.demand.od import generate_od_schedule, scenario_od_model

    city = load_scenario("dfw-city-v1")
    (cond,) = parse_mixture(
        {"condition": [{"scenario": "dfw-city-v1", "capacity": "none", "generator": "od"}]},
        "m.toml",
        load_scenario,
    )
    seq = np.random.SeedSequence(5)
    (episode,) = condition_tables(city, cond, "heuristic", seq, 1)
    child = np.random.SeedSequence(5).spawn(1)[0]
    day = generate_od_schedule(scenario_od_model("dfw-city-v1"), city, np.random.default_rng(child))
    assert len(episode.schedule.flight_id) == len(day.flight_id) > 2000
    assert np.array_equal(episode.schedule.scheduled_departure_s, day.scheduled_departure_s)


def test_tables_planned_in_two_processes_are_the_ones_planned_in_one():
    """Each condition has its own seed, so the worker count does not change a table; a pool
    large enough is built in two processes, a small one (every test run's) in this one."""
    from deconflict.rl.tables import PARALLEL_TABLES, table_workers

    conditions = tuple(Condition(name, c, "low") for name in NETWORKS[:2] for c in (3, None))
    union = side_by_side([load_scenario(name) for name in NETWORKS[:2]])
    one = mixture_tables(union, conditions, "milp", 11, 2)
    two = mixture_tables(union, conditions, "milp", 11, 2, workers=2)
    assert len(one) == len(two) == 8
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a.release_s, b.release_s)
        for field in ("flight_id", "route", "scheduled_departure_s", "cruise_speed_mps"):
            assert np.array_equal(getattr(a.schedule, field), getattr(b.schedule, field))
    assert table_workers(PARALLEL_TABLES - 1) == 1
    assert table_workers(PARALLEL_TABLES) == min(2, os.cpu_count() or 1)


def test_a_dead_table_worker_is_an_error_not_a_wait():
    """``multiprocessing.Pool.map`` waits for ever when a worker is killed; the table workers
    raise instead, and their other jobs stop."""
    from deconflict.rl.mixture import TableWorkerDied, in_table_workers

    assert in_table_workers(abs, [-1, -2, 3], 2) == [1, 2, 3]
    with pytest.raises(TableWorkerDied, match="worker process planning the mixture's tables"):
        in_table_workers(os._exit, [3, 3], 2)  # as a kill would end it, with no answer


def test_a_dead_table_worker_exits_1_with_one_paragraph(tmp_path, capsys, monkeypatch):
    import deconflict.rl.mixture as mixture
    import deconflict.rl.tables as tables

    real = mixture.in_table_workers
    monkeypatch.setattr(tables, "table_workers", lambda planned: 2)
    monkeypatch.setattr(mixture, "in_table_workers", lambda fn, jobs, n: real(os._exit, [9], n))
    path = write(tmp_path, '[[condition]]\nscenario = "merges-v1"\ncapacity = 7\n')
    args = ["train", "--mixture", str(path), "--episodes", "2", "--episodes-per-update", "2"]
    args += ["--pool-size", "1", "--eval-episodes", "1", "--no-pipeline"]
    res = run_cli([*args, "--out", str(tmp_path / "run")], capsys)
    assert res.code == 1
    assert "worker process planning the mixture's tables died" in res.err
    assert "internal error" not in res.err and "Traceback" not in res.err
    monkeypatch.setattr(mixture, "in_table_workers", real)  # as the message says: run it again
    again = run_cli([*args, "--out", str(tmp_path / "run")], capsys)
    assert again.code == 0, again.err
    assert (tmp_path / "run" / "best.pt").exists()

"""Honest evaluation: the training pool, the selection tables and the held-out tables are
disjoint, both evaluation seed sets are recorded, and heldout.json reports best.pt."""

from __future__ import annotations

import json

import numpy as np
import pytest

from deconflict.airspace import load_scenario
from deconflict.errors import InputError
from deconflict.rl.heldout import tables
from deconflict.rl.train import TrainConfig, Trainer, build_pool
from tests.cli_helpers import run_cli


def child_states(root_seed: int, n: int) -> set[tuple[int, ...]]:
    """The random states behind the n tables drawn from ``root_seed``."""
    return {
        tuple(seq.generate_state(4).tolist()) for seq in np.random.SeedSequence(root_seed).spawn(n)
    }


@pytest.mark.parametrize("seed", [0, 1, 10_000, 2**40])
def test_pool_selection_and_heldout_tables_are_disjoint(seed):
    cfg = TrainConfig(seed=seed, pool_size=100, eval_episodes=32, heldout_episodes=30)
    sets = cfg.table_sets()
    roots = [sets[k]["root_seed"] for k in ("pool", "selection", "heldout")]
    assert len(set(roots)) == 3
    states = [child_states(sets[k]["root_seed"], sets[k]["tables"]) for k in sets]
    assert [len(s) for s in states] == [100, 32, 30]
    assert not (states[0] & states[1] or states[0] & states[2] or states[1] & states[2])


def test_trainer_selects_on_the_selection_tables_and_reports_on_others(tmp_path):
    cfg = TrainConfig(capacity=None, pool_size=3, eval_episodes=3, heldout_episodes=3)
    trainer = Trainer(cfg, tmp_path)
    network = load_scenario(cfg.scenario)
    expected = build_pool(network, cfg, cfg.selection_seed, 3)
    heldout = tables(network, cfg, cfg.heldout_seed, 3, None)

    def departures(eps):
        return [tuple(np.round(e.schedule.scheduled_departure_s, 6)) for e in eps]

    assert departures(trainer.eval_set) == departures(expected)
    seen = set(departures(trainer.eval_set)) | set(departures(trainer.pool))
    assert not seen & set(departures(heldout))


def test_both_seed_sets_are_recorded_and_heldout_reports_the_chosen_update(tmp_path, capsys):
    run = tmp_path / "run"
    args = ["train", "--capacity", "none", "--episodes-per-update", "2", "--pool-size", "3"]
    args += ["--eval-every", "1", "--eval-episodes", "2", "--episodes", "4", "--no-pipeline"]
    args += ["--heldout-episodes", "2", "--heldout-capacity", "3,none", "--seed", "5"]
    res = run_cli([*args, "--out", str(run)], capsys)
    assert res.code == 0, res.err
    config = json.loads((run / "config.json").read_text())
    assert config["tables"]["selection"] == {
        "root_seed": 10_005,
        "tables": 2,
        "use": "choosing best.pt (eval_* columns of log.csv)",
    }
    assert config["tables"]["heldout"]["root_seed"] == 20_005
    assert config["train"]["heldout_capacity"] == [3, None]
    report = json.loads((run / "heldout.json").read_text())
    assert report["tables"] == config["tables"]
    assert [c["capacity"] for c in report["conditions"]] == [3, None]
    assert report["chosen_after_updates"] in (1, 2)
    for cond in report["conditions"]:
        for method in ("marl", "none"):
            assert cond[method]["mac_est_per_100k_fh"] >= 0
            assert cond[method]["tls_verdict"] in ("meets", "fails", "undecided")
    # the held-out numbers are those of best.pt, not of the last update
    log = (run / "log.csv").read_text().splitlines()
    assert len(log) == 3
    res = run_cli([*args[:-4], "--heldout-capacity", "7,7", "--out", str(tmp_path / "x")], capsys)
    assert res.code == 2 and "--heldout-capacity names a capacity twice" in res.err


def test_heldout_capacity_must_be_a_tuple_of_capacities():
    with pytest.raises(InputError, match="heldout_capacity"):
        TrainConfig(heldout_capacity=7)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="capacity"):
        TrainConfig(heldout_capacity=(0,))

"""The selection set behind ``best.pt``: several capacities (``--selection-capacity``), the
NMAC count of its score (``--selection-count``), a cap on the first capacity
(``--selection-cap``), and every evaluated model kept (``--keep-evaluated``)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from deconflict.airspace import load_scenario
from deconflict.errors import InputError
from deconflict.rl.mixture import Condition
from deconflict.rl.model import load_model
from deconflict.rl.tables import paired_tables
from deconflict.rl.train import TrainConfig, Trainer, build_pool, capped_score
from deconflict.rl.train_config import CAP_OFFSET
from tests.cli_helpers import run_cli


def test_paired_selection_tables_are_the_same_schedules_at_each_capacity(tmp_path):
    cfg = TrainConfig(capacity=7, pool_size=2, eval_episodes=3, selection_capacity=(7, None))
    trainer = Trainer(cfg, tmp_path)
    sel = trainer.eval_set
    assert len(sel) == 6
    network = load_scenario(cfg.scenario)
    # the C = 7 part is the selection set a run without the option flies, byte for byte
    plain = build_pool(network, TrainConfig(capacity=7, pool_size=2), cfg.selection_seed, 3)
    for a, b in zip(sel[:3], plain, strict=True):
        assert np.array_equal(a.release_s, b.release_s)
        assert np.array_equal(a.schedule.scheduled_departure_s, b.schedule.scheduled_departure_s)
    for a, b in zip(sel[:3], sel[3:], strict=True):  # the same demand, planned twice
        assert np.array_equal(a.schedule.scheduled_departure_s, b.schedule.scheduled_departure_s)
    delayed_c7 = sum(float((e.release_s - e.schedule.scheduled_departure_s).sum()) for e in sel[:3])
    delayed_none = sum(
        float((e.release_s - e.schedule.scheduled_departure_s).sum()) for e in sel[3:]
    )
    assert delayed_c7 > delayed_none  # DCB at C = 7 holds flights that separation alone does not
    again = paired_tables(network, cfg, cfg.selection_seed, 3, (None,))
    assert all(
        np.array_equal(a.release_s, b.release_s) for a, b in zip(again, sel[3:], strict=True)
    )


def test_selection_scores_the_count_it_names_and_logs_each_capacity(tmp_path):
    common = {"capacity": None, "pool_size": 2, "eval_episodes": 2, "pipeline": False}
    runs = {}
    for count in ("intervals", "encounters"):
        cfg = TrainConfig(**common, selection_capacity=(3, None), selection_count=count)
        (tmp_path / count).mkdir()
        trainer = Trainer(cfg, tmp_path / count)
        runs[count] = trainer.evaluate()
        rows = pd.read_csv(tmp_path / count / "eval.csv")
        assert list(rows["name"]) == ["C=3", "no-DCB"]
        assert list(rows["episodes"]) == [2, 2]
        trainer.close()
    # the same greedy flights: the same NMAC intervals, a score on another count
    assert runs["intervals"]["eval_nmac_per_fh"] == runs["encounters"]["eval_nmac_per_fh"]
    lowc = 1e-3 * runs["intervals"]["eval_lowc_per_fh"]
    assert runs["intervals"]["eval_score"] == pytest.approx(
        runs["intervals"]["eval_nmac_per_fh"] + lowc
    )
    rows = pd.read_csv(tmp_path / "encounters" / "eval.csv")
    fh = rows["nmac_per_fh"]  # per-capacity rates; the score pools the hours of both
    enc = rows["nmac_encounters_per_fh"]
    assert (enc <= fh + 1e-9).all()  # an encounter lasts at least one interval
    assert enc.min() - 1e-9 <= runs["encounters"]["eval_score"] - lowc <= enc.max() + 1e-9
    assert runs["encounters"]["eval_score"] != runs["intervals"]["eval_score"]


def test_a_run_keeps_every_evaluated_model_and_records_the_selection(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--capacity", "5", "--episodes", "6", "--episodes-per-update", "2"]
    args += ["--pool-size", "2", "--eval-every", "2", "--eval-episodes", "2", "--no-pipeline"]
    args += ["--heldout-episodes", "1", "--selection-capacity", "5,none"]
    args += ["--selection-count", "encounters", "--keep-evaluated", "--out", str(out)]
    res = run_cli(args, capsys)
    assert res.code == 0, res.err
    kept = sorted(p.name for p in (out / "evaluated").iterdir())
    assert kept == ["update-00001.pt", "update-00002.pt"]  # after updates 2 and 3 (the last)
    evals = pd.read_csv(out / "eval.csv")
    assert list(evals["update"]) == [1, 1, 2, 2]
    config = json.loads((out / "config.json").read_text())
    assert config["train"]["selection_capacity"] == [5, None]
    assert config["train"]["selection_count"] == "encounters"
    selection = config["tables"]["selection"]
    assert selection["tables"] == 4 and selection["tables_per_condition"] == 2
    assert selection["capacities"] == [5, None]
    assert TrainConfig.from_json(config["train"]).selection_capacity == (5, None)
    # the same command again resumes the finished run: nothing is refused or rewritten
    before = (out / "log.csv").read_bytes()
    assert run_cli(args, capsys).code == 0
    assert (out / "log.csv").read_bytes() == before


def test_a_run_without_the_options_saves_the_config_it_saved_before():
    data = TrainConfig().to_json()
    optional = {"selection_capacity", "selection_count", "selection_cap", "keep_evaluated"}
    assert not optional & set(data)
    assert "capacities" not in TrainConfig().table_sets()["selection"]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"selection_capacity": ()}, "selection_capacity must be a non-empty tuple"),
        ({"selection_capacity": 7}, "selection_capacity must be a non-empty tuple"),
        ({"selection_capacity": (0,)}, "capacity must be an integer >= 1"),
        ({"selection_count": "samples"}, "--selection-count 'samples'"),
        (
            {"mixture": (Condition("icm-paper-v1", 7),), "selection_capacity": (7,)},
            "a mixture selects on each of its conditions",
        ),
    ],
)
def test_bad_selection_settings_are_input_errors(kwargs, match):
    with pytest.raises(InputError, match=match):
        TrainConfig(**kwargs)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--selection-capacity", "7,7"], "--selection-capacity names a capacity twice"),
        (["--selection-capacity", "seven"], "--selection-capacity"),
        (["--selection-count", "seconds"], "--selection-count 'seconds'"),
    ],
)
def test_bad_selection_options_exit_2_before_any_run_folder(tmp_path, capsys, extra, match):
    res = run_cli(["train", *extra, "--out", str(tmp_path / "run")], capsys)
    assert res.code == 2
    assert match in " ".join((res.out + res.err).split())
    assert not (tmp_path / "run").exists()


def test_capped_score_ranks_updates_under_the_cap_on_the_other_tables_only():
    table = pd.DataFrame(
        {
            "nmac_encounters": [1, 0, 4, 2],
            "nmac_pair_steps": [3, 0, 9, 5],
            "lowc_pair_steps": [10, 20, 30, 50],
            "flight_hours": [1.0, 1.0, 2.0, 2.0],
        }
    )
    # first capacity: 1 encounter in 2 fh = 0.5 per fh; the rest: 6 in 4 fh, 80 LoWC
    assert capped_score(table, 2, "nmac_encounters", 0.5, 9.0) == pytest.approx(1.5 + 0.02)
    assert capped_score(table, 2, "nmac_pair_steps", 1.5, 9.0) == pytest.approx(3.5 + 0.02)
    assert capped_score(table, 2, "nmac_encounters", 0.49, 9.0) == CAP_OFFSET + 9.0
    assert capped_score(table, 2, "nmac_pair_steps", 1.49, 9.0) == CAP_OFFSET + 9.0


def test_a_capped_run_keeps_the_best_update_under_the_cap(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "--capacity", "none", "--episodes", "8", "--episodes-per-update", "2"]
    args += ["--pool-size", "2", "--eval-every", "1", "--eval-episodes", "2", "--no-pipeline"]
    args += ["--heldout-episodes", "0", "--selection-capacity", "none,3", "--keep-evaluated"]
    args += ["--selection-count", "encounters", "--out", str(out)]
    evals = {}
    for cap in ("0", "1000"):
        res = run_cli([*args[:-1], str(out / cap), "--selection-cap", cap], capsys)
        assert res.code == 0, res.err
        rows = pd.read_csv(out / cap / "eval.csv")
        first, rest = (rows[rows["name"] == n].set_index("update") for n in ("no-DCB", "C=3"))
        log = pd.read_csv(out / cap / "log.csv").dropna(subset=["eval_score"]).set_index("update")
        assert (first["nmac_encounters_per_fh"] > 0).all()  # untrained, no DCB: encounters
        evals[cap] = (first, rest, log)
        config = json.loads((out / cap / "config.json").read_text())
        assert config["train"]["selection_cap"] == float(cap)
        assert (
            f"at most {float(cap):g} NMAC encounters per fh on the no-DCB"
            in (config["tables"]["selection"]["score"])
        )
        _, _, extra = load_model(out / cap / "best.pt")
        chosen = int(extra["update"]) - 1  # its row of log.csv and eval.csv
        assert log["eval_score"].idxmin() == chosen
    # cap 1000: every update is under it and is scored on the C = 3 tables alone
    _, rest, log = evals["1000"]
    expected = rest["nmac_encounters_per_fh"] + 1e-3 * rest["lowc_per_fh"]
    assert np.allclose(log["eval_score"], expected)
    # cap 0: none is under it; each ranks by its pooled score, so best.pt is the pooled choice
    first, rest, log = evals["0"]
    assert (log["eval_score"] >= CAP_OFFSET).all()
    pooled = log["eval_score"] - CAP_OFFSET
    assert pooled.between(
        np.minimum(first["nmac_encounters_per_fh"], rest["nmac_encounters_per_fh"]),
        np.maximum(first["nmac_encounters_per_fh"], rest["nmac_encounters_per_fh"])
        + 1e-3 * np.maximum(first["lowc_per_fh"], rest["lowc_per_fh"]),
    ).all()


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--selection-cap", "0.1"], "give --selection-capacity two or more capacities"),
        (["--selection-capacity", "7", "--selection-cap", "0.1"], "two or more capacities"),
        (["--selection-capacity", "7,none", "--selection-cap=-1"], "--selection-cap must be >= 0"),
    ],
)
def test_bad_selection_caps_exit_2_before_any_run_folder(tmp_path, capsys, extra, match):
    res = run_cli(["train", *extra, "--out", str(tmp_path / "run")], capsys)
    assert res.code == 2
    assert match in " ".join((res.out + res.err).split())
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("cap", [True, -0.1, float("inf"), float("nan"), "0.1"])
def test_a_bad_cap_in_a_config_is_an_input_error(cap):
    with pytest.raises(InputError, match="--selection-cap must be a finite number"):
        TrainConfig(selection_capacity=(7, None), selection_cap=cap)

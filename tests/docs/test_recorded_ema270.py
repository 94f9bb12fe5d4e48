"""The moving average with a 270-table selection set (``PREREGISTERED-ema270.md`` in
``docs/data/recorded/wide-mixture/``): seed 4 is the command itself, and flying its kept
models offline gives exactly what it logged, so the folders rebuilt for seeds 0-3 from the
average runs are what the command would have written; the saved summary is what
``w20k/ema270/study.py`` computes, and the recorded outcome is the summary's."""

from __future__ import annotations

import json
import runpy
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest

W20K = Path(__file__).resolve().parents[2] / "docs/data/recorded/wide-mixture/w20k"
HERE = W20K / "ema270"
EVAL = ["eval_nmac_per_fh", "eval_lowc_per_fh", "eval_airborne_delay_s", "eval_score"]
SEEDS = sorted(int(p.name.split("-")[1]) for p in HERE.glob("seed-[0-9]"))


def _study() -> SimpleNamespace:
    """The study's script as a namespace (it is not a package; ``main`` does not run)."""
    return SimpleNamespace(**runpy.run_path(str(HERE / "study.py")))


def _training(log: pd.DataFrame) -> pd.DataFrame:
    return log[[c for c in log.columns if not c.startswith("eval_") and c != "best_score"]]


def _flown(path: Path) -> pd.DataFrame:
    """A flight's rows in the log's numbering (a model's update is its log row + 1)."""
    flown = pd.read_csv(path)
    return flown.assign(update=flown["update"] - 1).set_index("update").sort_index()


def test_every_seed_is_there() -> None:
    """So that the tests below never pass by having nothing to check."""
    assert SEEDS == [0, 1, 2, 3, 4]


def test_seed_4_is_the_command_and_its_offline_flight_is_its_log() -> None:
    folder = HERE / "seed-4"
    train = json.loads((folder / "config.json").read_text())["train"]
    assert train["eval_episodes"] == 270 and train["ppo"]["ema_decay"] == pytest.approx(0.98)
    assert train["keep_evaluated"] is True and train["seed"] == 4
    log = pd.read_csv(folder / "log.csv")
    raw = pd.read_csv(W20K / "seed-4" / "log.csv")
    pd.testing.assert_frame_equal(_training(log), _training(raw))  # neither option trains
    evals = log[log["eval_score"].notna()].set_index("update")[EVAL]
    flown = _flown(HERE / "sel-s4.csv")
    assert (flown["tables"] == 270).all() and (flown["root"].astype(str) == "selection").all()
    pd.testing.assert_frame_equal(flown[EVAL], evals, check_exact=True)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_rebuilt_folder_is_the_average_run_with_its_270_table_flight(seed: int) -> None:
    folder = HERE / f"seed-{seed}"
    train = json.loads((folder / "config.json").read_text())["train"]
    source = json.loads((W20K / "ema" / f"seed-{seed}" / "config.json").read_text())["train"]
    assert {k for k in train.keys() | source.keys() if train.get(k) != source.get(k)} == {
        "eval_episodes"
    }
    assert train["eval_episodes"] == 270
    tables = json.loads((folder / "config.json").read_text())["tables"]["selection"]
    assert tables == {**tables, "root_seed": 10000 + seed, "tables_per_condition": 10}
    log = pd.read_csv(folder / "log.csv")
    average = pd.read_csv(W20K / "ema" / f"seed-{seed}" / "log.csv")
    pd.testing.assert_frame_equal(_training(log), _training(average))
    flown = _flown(HERE / f"sel-s{seed}.csv")
    assert (flown["tables"] == 270).all() and (flown["root"] == 10000 + seed).all()
    evals = log[log["eval_score"].notna()].set_index("update")
    pd.testing.assert_frame_equal(flown[EVAL], evals[EVAL], check_exact=True)
    # best_score as the trainer keeps it: the lowest score so far, and best.pt its first update
    assert log["best_score"].tolist() == pytest.approx(
        log["eval_score"].fillna(float("inf")).cummin().tolist()
    )
    held = json.loads((folder / "heldout.json").read_text())
    assert held["chosen_after_updates"] - 1 == evals["eval_score"].idxmin()  # log numbering
    assert held["selection_score"] == pytest.approx(evals["eval_score"].min(), rel=1e-15)


def test_rebuilt_best_score_follows_the_trainers_rule_on_a_hand_built_log() -> None:
    log = pd.DataFrame(
        {"update": [0, 1, 2, 3, 4], "eval_score": [float("nan"), 3.0, float("nan"), 3.0, 2.0]}
    )
    for column in EVAL[:-1]:
        log[column] = log["eval_score"]
    flown = pd.DataFrame({"update": [2, 4, 5], **{c: [5.0, 1.0, 0.5] for c in EVAL}})
    out = _study().rebuilt_log(log, flown)
    assert out["eval_score"].tolist()[1::2] == [5.0, 1.0]
    assert out["best_score"].tolist() == [float("inf"), 5.0, 5.0, 1.0, 0.5]
    with pytest.raises(SystemExit, match="not the log's evaluated updates"):
        _study().rebuilt_log(log, flown.iloc[:2])


def test_saved_summary_is_recomputed_from_the_saved_runs() -> None:
    pd.testing.assert_frame_equal(
        _study().table().reset_index(drop=True),
        pd.read_csv(HERE / "summary.csv"),
        check_dtype=False,
        rtol=1e-12,
    )


def test_each_seeds_rule_is_its_heldout_stability() -> None:
    from deconflict.rl.stability import stability

    summary = pd.read_csv(HERE / "summary.csv").set_index("seed")
    for seed in SEEDS:
        s = stability(pd.read_csv(HERE / f"seed-{seed}" / "log.csv"))
        held = json.loads((HERE / f"seed-{seed}" / "heldout.json").read_text())["stability"]
        assert held["ratio_after_best"] == pytest.approx(s["ratio_after_best"], rel=1e-12)
        assert bool(summary.loc[seed, "sel270_keeps_rule"]) is (not s["collapsed"])


def test_the_recorded_outcome_is_the_summarys() -> None:
    """PREREGISTERED-ema270.md's outcome: test 1 holds on all 5 seeds and the guard's best.pt
    clause fails on seed 2 (by its words; by its numbers on seeds 2 and 4: its correction), so
    it keeps the rule at the cost of safety."""
    summary = pd.read_csv(HERE / "summary.csv").set_index("seed")
    assert summary["sel270_keeps_rule"].all() and summary["guard_no_dcb"].all()
    assert summary.index[~summary["guard"]].tolist() == [2]
    assert summary.index[~summary["guard_as_written"]].tolist() == [2, 4]
    assert summary.loc[2, "chosen_fresh270"] > 1.5 * summary.loc[2, "raw_chosen_fresh270"]


def test_raw_best_pt_is_the_update_of_the_lowest_score_not_of_the_lowest_nmac() -> None:
    """The correction of PREREGISTERED-ema270.md: best.pt is the first update of the lowest
    selection score, which for raw seeds 1 and 4 is not that of the lowest NMAC/fh."""
    study = _study()
    for seed in range(5):
        log = pd.read_csv(W20K / f"seed-{seed}" / "log.csv")
        evals = log[log["eval_score"].notna()].set_index("update")
        held = json.loads((W20K / f"seed-{seed}" / "heldout.json").read_text())
        assert held["chosen_after_updates"] - 1 == evals["eval_score"].idxmin()
        lowest_nmac = evals["eval_nmac_per_fh"].idxmin()
        assert bool(lowest_nmac != evals["eval_score"].idxmin()) is (seed in (1, 4))
        flown = _flown(W20K / "noise" / f"curve-s{seed}.csv")
        chosen = flown.loc[evals["eval_score"].idxmin(), "eval_nmac_per_fh"]
        assert study.raw_best_fresh(seed) == chosen
    assert round(study.raw_best_fresh(1), 3) == 0.401 and round(study.raw_best_fresh(4), 3) == 0.276


def test_the_shorter_average_is_its_command_and_its_outcome_the_summarys() -> None:
    """PREREGISTERED-ema95.md: seed 2 with decay 0.95 trains as the raw run, keeps the rule,
    fails the guard's best.pt clause (as ``passes.py`` decided in the chain), so no other seed
    ran."""
    study = W20K / "ema95"
    assert sorted(p.name for p in study.glob("seed-[0-9]")) == ["seed-2"]
    train = json.loads((study / "seed-2" / "config.json").read_text())["train"]
    assert train["eval_episodes"] == 270 and train["ppo"]["ema_decay"] == pytest.approx(0.95)
    log = pd.read_csv(study / "seed-2" / "log.csv")
    pd.testing.assert_frame_equal(_training(log), _training(pd.read_csv(W20K / "seed-2/log.csv")))
    pd.testing.assert_frame_equal(
        _study().table(study).reset_index(drop=True),
        pd.read_csv(study / "summary.csv"),
        check_dtype=False,
        rtol=1e-12,
    )
    row = pd.read_csv(study / "summary.csv").set_index("seed").loc[2]
    assert bool(row["sel270_keeps_rule"]) and bool(row["guard_no_dcb"])
    assert not bool(row["guard_best_pt"]) and not bool(row["guard"])
    chain = (study / "chain.log").read_text()
    assert "'passes': False" in chain and "seed 4 not run (seed 2 did not pass)" in chain


def test_the_remedies_table_is_recomputed_from_the_saved_summaries() -> None:
    table = SimpleNamespace(**runpy.run_path(str(W20K / "remedies.py"))).table()
    pd.testing.assert_frame_equal(
        table.reset_index(drop=True).astype(str),
        pd.read_csv(W20K / "remedies.csv", dtype=str, keep_default_na=False),
    )
    rows = table.set_index("study")
    assert rows.loc["ema270", "own-table rule"] == "5 of 5"
    assert rows.loc["raw recipe", "own-table rule"] == "1 of 5"


def test_the_30k_runs_are_their_command_and_their_summary_is_recomputed() -> None:
    """PREREGISTERED-ema30k.md: seeds 2 then 4 of the 30,000-episode command, then (its
    addendum) seeds 0, 1 and 3."""
    study = W20K / "ema30k"
    seeds = _study().seeds_of(study)
    assert seeds == [0, 1, 2, 3, 4]
    for seed in seeds:
        train = json.loads((study / f"seed-{seed}" / "config.json").read_text())["train"]
        assert train["episodes"] == 30000 and train["eval_episodes"] == 270
        assert train["ppo"]["ema_decay"] == pytest.approx(0.98) and train["seed"] == seed
        log = pd.read_csv(study / f"seed-{seed}" / "log.csv")
        assert len(log) == 938 and log["eval_nmac_per_fh"].notna().sum() == 94
    pd.testing.assert_frame_equal(
        _study().table(study).reset_index(drop=True),
        pd.read_csv(study / "summary.csv"),
        check_dtype=False,
        rtol=1e-12,
    )
    # the outcome: seed 1 breaks the rule, so the recipe does not meet the goal; every seed
    # keeps the guard by its words, seed 4 not by the first number
    summary = pd.read_csv(study / "summary.csv").set_index("seed")
    assert summary["sel270_keeps_rule"].tolist() == [True, False, True, True, True]
    assert summary.loc[1, "sel270_ratio"] > 2 and summary["guard"].all()
    assert summary["guard_as_written"].tolist() == [True, True, True, True, False]
    assert summary["train_wall_s"].notna().all()


def test_seed_1s_late_step_of_the_30k_runs_is_where_the_outcome_says() -> None:
    """PREREGISTERED-ema30k.md, outcome of the addendum: seed 1's step between updates 849 and
    859, per condition (mean of the five evaluations from 859 on minus the five up to 849)."""
    log = pd.read_csv(W20K / "ema30k" / "seed-1" / "log.csv").set_index("update")
    assert round(log.loc[849, "eval_nmac_per_fh"], 3) == 0.214
    assert round(log.loc[859, "eval_nmac_per_fh"], 3) == 0.311
    assert log.loc[859:, "eval_nmac_per_fh"].dropna().between(0.305, 0.34).all()
    rows = pd.read_csv(W20K / "ema30k" / "seed-1" / "eval.csv")
    table = rows.pivot(index="name", columns="update", values="nmac_per_fh")
    step = table[[859, 869, 879, 889, 899]].mean(axis=1) - table[[809, 819, 829, 839, 849]].mean(
        axis=1
    )
    network = step.index.str.split(" ").str[0]
    dcb = step[(network == "icm-paper-v1") & step.index.str.contains(r"C=[3579] ")]
    assert len(dcb) == 12 and int((dcb > 0).sum()) == 11
    assert round(dcb[dcb > 0].min(), 2) == 0.09 and round(dcb.max(), 2) == 0.67
    assert round(step[network == "merges-v1"].mean(), 2) == -0.24
    assert round(step[network == "crossings-v1"].mean(), 2) == 0.06

"""Whether late jumps come with a flipped departure decision (``PREREGISTERED-departure.md`` in
``wide-mixture/``): the saved tables are what ``w20k/departure/read.py`` computes from the saved
greedy decisions and curves, the runs are the registered ones, and the outcome is the tables'."""

from __future__ import annotations

import runpy
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest

HERE = Path(__file__).resolve().parents[2] / "docs/data/recorded/wide-mixture/w20k/departure"


@pytest.fixture(scope="module")
def read() -> SimpleNamespace:
    return SimpleNamespace(**runpy.run_path(str(HERE / "read.py")))


@pytest.fixture(scope="module")
def tables(read: SimpleNamespace) -> dict[str, pd.DataFrame]:
    return read.compute()


@pytest.mark.parametrize("name", ["pairs.csv", "readings.csv"])
def test_saved_table_is_recomputed(tables: dict[str, pd.DataFrame], name: str) -> None:
    saved = pd.read_csv(HERE / name, keep_default_na=False, na_values=[""])
    mine = tables[name]
    if "inputs" in saved:
        saved["inputs"] = saved["inputs"].fillna("")
    pd.testing.assert_frame_equal(mine, saved, check_dtype=False, rtol=1e-5)


def test_every_registered_run_and_kept_model_is_there(read: SimpleNamespace) -> None:
    greedy = pd.read_csv(HERE / "greedy.csv.gz")
    inputs = pd.read_csv(HERE / "inputs.csv")
    assert len(read.RUNS) == 15 and set(greedy["run"]) == set(read.RUNS)
    assert len(inputs) == 36 and inputs["at_commonest"].min() > 0
    kept = greedy.groupby("run")["update"].nunique()
    assert all(kept[r] == (94 if r.startswith("ema30k") else 63) for r in read.RUNS)
    assert (greedy.groupby(["run", "update"]).size() == 36).all()
    # the input of seed 1's step is among them, with what the step study measured there
    d66 = greedy[(greedy["run"] == "ema30k-s1") & (greedy["route"] == "icm-paper-v1/D")]
    d66 = d66[d66["cruise_kt"] == 66].set_index("update")
    assert round(d66.loc[849, "p_up"], 3) == 0.506 and d66.loc[849, "greedy"] == 2
    assert d66.loc[859, "greedy"] == 1


def test_a_change_ignores_hold_and_speed_up_at_the_speed_ceiling(read: SimpleNamespace) -> None:
    a = pd.DataFrame({"route": ["r", "r", "r"], "cruise_kt": [70, 70, 66], "greedy": [1, 1, 2]})
    b = a.assign(greedy=[2, 0, 2])
    assert read.changed(a, b) == ["r 70"]  # hold -> slow-down at 70 kt counts, -> speed-up not
    assert read.changed(a, a.assign(greedy=[2, 1, 1])) == ["r 66"]


def test_the_permutation_reading_follows_its_words(read: SimpleNamespace) -> None:
    big = pd.DataFrame(
        {
            "run": ["a"] * 40,
            "jump": [1.0] * 5 + [0.01] * 35,
            "change": [True] * 5 + [False] * 35,
        }
    )
    r = read.reading(big, "hand-built")
    assert r["ratio"] == pytest.approx(100) and r["p"] < 0.01 and r["verdict"] == "supports"
    flat = big.assign(jump=[0.1] * 40)
    assert read.reading(flat, "flat")["verdict"] == "against"


def test_the_outcome_is_the_readings(tables: dict[str, pd.DataFrame]) -> None:
    r = tables["readings.csv"].set_index("reading")
    main = r.loc["all 15 runs"]
    assert (main["pairs"], main["with_change"]) == (545, 44)
    assert round(main["ratio"], 2) == 1.04 and round(main["p"], 3) == 0.036
    assert main["verdict"] == "against"
    without = r.loc["without ema30k-s1"]
    assert round(without["ratio"], 2) == 1.03 and round(without["p"], 2) == 0.16
    assert without["verdict"] == "against"
    pairs = tables["pairs.csv"]
    top = pairs.nlargest(10, "jump")
    assert int(top["change"].sum()) == 1
    assert top[top["change"]][["run", "update"]].values.tolist() == [["ema30k-s1", 849]]
    assert (top[~top["change"]]["run"] == "ent-s0").all()
    runs_with = pairs[pairs["change"]].groupby("run").size().to_dict()
    assert runs_with == {
        "ema-s1": 9,
        "ema30k-s1": 11,
        "ema30k-s2": 3,
        "ema30k-s3": 2,
        "ema30k-s4": 19,
    }

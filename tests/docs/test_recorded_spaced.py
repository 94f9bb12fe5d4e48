"""The ``ema30k`` curves on plans spaced at resources (``PREREGISTERED-spaced.md`` in
``wide-mixture/``): the saved tables are what ``w20k/spaced/read.py`` computes from the saved
plans and flights, the flights are the registered ones, the standard flights reproduce the
recorded curves, the spaced plans keep their spacing, and the outcome is the tables'."""

from __future__ import annotations

import io
import runpy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from deconflict.airspace.scenarios import load_scenario
from deconflict.demand.schedule import Schedule
from deconflict.strategic import StrategicOptions
from deconflict.strategic.problem import build_problem
from deconflict.strategic.verify import plan_violations

HERE = Path(__file__).resolve().parents[2] / "docs/data/recorded/wide-mixture/w20k/spaced"


@pytest.fixture(scope="module")
def read() -> SimpleNamespace:
    return SimpleNamespace(**runpy.run_path(str(HERE / "read.py")))


@pytest.fixture(scope="module")
def tables(read: SimpleNamespace) -> dict[str, pd.DataFrame]:
    return read.compute()


@pytest.mark.parametrize("name", ["curves.csv", "groups.csv", "plans.csv", "readings.csv"])
def test_saved_table_is_recomputed(tables: dict[str, pd.DataFrame], name: str) -> None:
    saved = pd.read_csv(HERE / name)
    mine = pd.read_csv(io.StringIO(tables[name].to_csv(index=False, float_format="%.6g")))
    pd.testing.assert_frame_equal(mine, saved, check_dtype=False, rtol=1e-5)


def test_the_flights_are_the_registered_ones(read: SimpleNamespace) -> None:
    flights = pd.read_csv(HERE / "flights.csv.gz")
    spaced = flights[flights["set"] == "spaced"]
    assert (spaced.groupby(["model", "update"]).size() == 270).all()
    for seed in read.SEEDS:
        mine = spaced[spaced["model"].str.contains(f"ema30k-s{seed}/")]
        assert sorted(mine["update"].unique()) == list(range(10, 940, 10))[:93] + [938]
    standard = flights[flights["set"] == "standard"]
    summary = pd.read_csv(HERE.parent / "ema30k" / "summary.csv")
    chosen = {
        f"ema30k-s{s}/evaluated/update-{u:05d}.pt"
        for s, u in zip(summary["seed"], summary["chosen_update"], strict=True)
    }
    chosen |= {f"ema30k-s1/evaluated/update-{u:05d}.pt" for u in (849, 859)}
    assert {m.split("/runs/")[1] for m in standard["model"].unique()} == chosen


def test_the_spaced_plans_keep_capacity_and_spacing(read: SimpleNamespace) -> None:
    """Three tables with DCB, re-checked by ``plan_violations`` with the registered spacing,
    and the no-DCB tables unchanged."""
    plans = pd.read_csv(HERE / "plans.csv.gz")
    mix = read.conditions()
    for k in (5, 14, 23):  # icm-paper-v1 C=3 and C=7, merges-v1 C=7, all at high demand
        cond = mix[k]
        assert cond.capacity is not None
        rows = plans[(plans["condition"] == k) & (plans["table"] == 0)]
        network = load_scenario(cond.scenario)
        schedule = _schedule(rows)
        # 11 s less 1 ms: the file keeps releases and speeds to 1e-6, which moves a passage
        # by a few microseconds (the planner verified the plan at full precision)
        options = StrategicOptions(capacity=cond.capacity, min_spacing_s=10.999)
        problem = build_problem(schedule, network, options)
        assert plan_violations(problem, rows["spaced_release_s"].to_numpy()) == []
        # the run's own plan does not keep it (what the test is about)
        assert plan_violations(problem, rows["release_s"].to_numpy())
    none = plans[plans["status"] == "separation"]
    assert len(none) and np.array_equal(none["release_s"], none["spaced_release_s"])


def _schedule(rows: pd.DataFrame) -> Schedule:
    return Schedule(
        np.array([f"f{i}" for i in range(len(rows))]),
        rows["route"].to_numpy(),
        rows["scheduled_s"].to_numpy(),
        rows["cruise_mps"].to_numpy(),
    )


def test_the_outcome_is_the_readings(tables: dict[str, pd.DataFrame]) -> None:
    r = tables["readings.csv"]
    assert r.loc[r["reading"] == "standard flights vs curve files", "spaced"].item() < 1e-5
    s1 = r[r["reading"] == "S1"].set_index("seed")
    assert [round(v, 2) for v in s1["spaced"]] == [2.19, 2.29, 2.03, 1.13, 1.27]
    assert list(s1["standard_keeps"]) == [False, False, True, True, True]
    assert list(s1["spaced_keeps"]) == [False, False, False, True, True]
    verdict = r[r["reading"] == "S1 verdict"].iloc[0]
    assert verdict["spaced"] == 2 and verdict["verdict"] == "no"
    s2 = r[r["reading"] == "S2"].iloc[0]
    assert round(s2["standard"], 2) == 2.20 and round(s2["spaced"], 2) == 1.44
    assert s2["verdict"] == "unclear"


def test_the_verdicts_follow_their_words(read: SimpleNamespace) -> None:
    assert read.s1_verdict(5) == "spacing removes the fresh-table failures"
    assert read.s1_verdict(4) == "partly" and read.s1_verdict(3) == "no"
    assert read.s2_verdict(1.2) == "the step needs the synchronized plans"
    assert read.s2_verdict(1.3) == "unclear" and read.s2_verdict(1.5) == "it does not"


def test_what_the_outcome_quotes_beside(tables: dict[str, pd.DataFrame]) -> None:
    g = tables["groups.csv"]
    dcb = g[~g["group"].str.endswith("none")]
    by = dcb.pivot_table(index="seed", columns="set", values="nmac_per_fh", aggfunc="size")
    assert (by == 4).all().all()  # four DCB groups per seed and set
    plans = tables["plans.csv"]
    spaced = plans[plans["set"] == "spaced"]
    assert spaced.loc[spaced["name"].str.contains("C="), "pairs_within_1s_per_table"].max() == 0
    c3 = plans[plans["name"].str.startswith("icm-paper-v1 C=3 ") & (plans["set"] == "standard")]
    assert c3["pairs_within_1s_per_table"].between(24.8, 26.6).all()
    none = plans[plans["statuses"] == "separation"]
    assert len(none) == 7

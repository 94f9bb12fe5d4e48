"""The diagnostic of seed 1's late step (``PREREGISTERED-step.md`` in ``wide-mixture/``): the
flights are the registered ones, every saved table is what ``w20k/step/read.py`` computes from
the saved flights, and the numbers the outcome and the docs quote are those tables'."""

from __future__ import annotations

import ast
import runpy
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import torch

W20K = Path(__file__).resolve().parents[2] / "docs/data/recorded/wide-mixture/w20k"
HERE = W20K / "step"
KEPT = ("699", *(str(r) for r in range(789, 930, 10)), "937")
LINE = tuple(f"849+{a}" for a in (0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875))


def _script(name: str) -> SimpleNamespace:
    """A study script as a namespace (``main`` does not run)."""
    return SimpleNamespace(**runpy.run_path(str(HERE / name)))


@pytest.fixture(scope="module")
def read() -> SimpleNamespace:
    return _script("read.py")


@pytest.fixture(scope="module")
def tables(read: SimpleNamespace) -> dict[str, pd.DataFrame]:
    return read.compute()


def test_the_flights_are_the_registered_ones() -> None:
    probe = pd.read_csv(HERE / "probe.csv.gz", dtype={"update": str, "reference": str})
    assert tuple(probe["update"].drop_duplicates()) == KEPT + LINE
    assert (probe.groupby("update").size() == 2160).all()
    for _, flown in probe.groupby("update"):
        assert sorted(flown["root"].unique()) == [90000, 90001, 90002, 90003]
        assert (
            flown.groupby("root")["table"].agg(["min", "max", "size"]).values == [0, 539, 540]
        ).all()
        assert (flown["condition"] == flown["table"] // 20).all()
    reference = probe.drop_duplicates("update").set_index("update")["reference"].fillna("")
    nexts = dict(zip(KEPT[1:-1], KEPT[2:], strict=True))
    assert {u: r for u, r in reference.items() if r} == nexts


def test_the_probe_flew_the_selection_set_as_the_run_did() -> None:
    """run.log's check: the probe's NMAC/fh of rows 849 and 859 on the run's own selection set
    is the run's logged evaluation."""
    line = next(x for x in (HERE / "run.log").read_text().splitlines() if x.startswith("check "))
    got = ast.literal_eval(line.removeprefix("check "))
    log = pd.read_csv(W20K / "ema30k/seed-1/log.csv").set_index("update")["eval_nmac_per_fh"]
    for row in (849, 859):
        assert got[row] == pytest.approx(log[row], rel=1e-6)


@pytest.mark.parametrize(
    "name", ["curve.csv", "groups.csv", "readings.csv", "mechanism.csv", "intervention.csv"]
)
def test_saved_table_is_recomputed_from_the_saved_flights(
    tables: dict[str, pd.DataFrame], name: str
) -> None:
    saved = pd.read_csv(HERE / name, dtype={"update": str, "reference": str})
    mine = tables[name]
    if "reference" in saved:
        saved["reference"] = saved["reference"].fillna("")
    pd.testing.assert_frame_equal(mine, saved, check_dtype=False, rtol=1e-5)


def test_bootstrap_resamples_tables_within_their_condition(read: SimpleNamespace) -> None:
    conditions = np.repeat([0, 1, 2], [5, 3, 4])
    w = read.weights(conditions)
    assert w.shape == (read.RESAMPLES, 12)
    for c, n in ((0, 5), (1, 3), (2, 4)):
        assert (w[:, conditions == c].sum(axis=1) == n).all()
    assert not np.array_equal(w[0], w[1])
    a = {"n": np.array([2.0, 0, 4]), "h": np.array([1.0, 1, 2])}
    b = {"n": np.array([1.0, 1, 1]), "h": np.array([1.0, 1, 1])}
    point, lo, hi = read.ratio(read.weights(np.array([0, 0, 1])), a, b, "n", "h")
    assert point == pytest.approx((6 / 4) / (3 / 3))
    assert lo <= point <= hi


def test_interpolated_weights_are_the_straight_line(tmp_path: Path) -> None:
    from deconflict.rl.inference import resolve_model
    from deconflict.rl.model import load_model, save_model

    net, spec, _ = load_model(resolve_model(None))
    other, _, _ = load_model(resolve_model(None))
    with torch.no_grad():
        for p in other.parameters():
            p.add_(1.0)
    save_model(tmp_path / "a.pt", net, spec, {"update": 850})
    save_model(tmp_path / "b.pt", other, spec, {"update": 860})
    weights = _script("probe.py").weights
    mid, label = weights(f"{tmp_path / 'a.pt'}@0.25@{tmp_path / 'b.pt'}")
    assert label == "849+0.25"
    for k, v in mid.state_dict().items():
        assert torch.allclose(v, net.state_dict()[k] + 0.25)
    assert weights(str(tmp_path / "b.pt"))[1] == "859"


def test_the_outcome_is_the_readings(tables: dict[str, pd.DataFrame]) -> None:
    """The outcome of PREREGISTERED-step.md and the train page quote these."""
    r = tables["readings.csv"].set_index("reading")
    verdicts = list(r["verdict"])
    assert verdicts == ["real", "both", "both", "an ordinary one", "cliff", "breaks"]
    r1 = r.iloc[0]
    assert (round(r1["value"], 2), round(r1["lo"], 2), round(r1["hi"], 2)) == (1.81, 1.64, 2.01)
    assert round(r.iloc[1]["value"], 2) == 1.57 and round(r.iloc[2]["value"], 2) == 1.16
    assert round(r.iloc[3]["value"] * 100, 2) == 0.23
    line = tables["curve.csv"].set_index("update").loc[["849", *LINE, "859"], "nmac_per_fh"]
    step = np.diff(line.to_numpy())
    assert int(step.argmax()) == 2  # from alpha = 1/4 to 3/8
    assert step.max() > 0.95 * (line.iloc[-1] - line.iloc[0])
    groups = tables["groups.csv"].set_index("group")
    low = groups.loc["icm-paper-v1 with DCB, C = 1-5"]
    assert (round(low["nmac_before"], 3), round(low["nmac_after"], 3)) == (0.056, 0.337)
    assert round(low["ratio"], 1) == 6.0 and low["ratio_lo"] > 4.5
    assert (
        groups.loc["icm-paper-v1 without DCB", "ratio_lo"]
        < 1
        < groups.loc["icm-paper-v1 without DCB", "ratio_hi"]
    )
    moves = pd.read_csv(HERE / "params.csv").set_index("update")["relative_move"]
    assert round(moves[859] * 100, 2) == 0.12
    assert moves[859] < moves.loc[:849].min()


def test_the_mechanism_is_as_documented(tables: dict[str, pd.DataFrame]) -> None:
    facts = tables["mechanism.csv"].set_index("fact")["value"]

    def fact(start: str) -> float:
        (value,) = [v for k, v in facts.items() if k.startswith(start)]
        return float(value)

    assert fact("decisions 849+0.25") == 667 and fact("of those, hold") == 591
    assert fact("of those flips, with no intruder") == 578
    assert fact("of those flips, at one input") == 449
    assert round(fact("that input: speed"), 4) == round((66 - 10) / 60, 4)
    assert fact("kept models whose greedy") == 1 and fact("the change, after row") == 849
    assert round(fact("p(speed-up) there, row 849"), 3) == 0.506
    assert round(fact("p(speed-up) there, row 859"), 3) == 0.489
    assert fact("alpha step") == 3
    assert fact("U-D NMAC encounters, C = 1-5 with DCB, 849+0.25") == 0
    assert fact("U-D NMAC encounters, C = 1-5 with DCB, 859") == 48
    assert fact("of 849+0.375's, in the one commonest geometry") == 48
    assert fact("that geometry: closest approach") == 147.6
    assert fact("that geometry: U departs after D") == 5.27
    assert fact("tables with such an encounter") == 42
    assert fact("largest gap between the two nominal N_2") < 0.001


def test_the_passage_counts_are_their_scripts_and_the_docs_quote_them(tmp_path: Path) -> None:
    saved = pd.read_csv(HERE / "passages.csv")
    assert list(saved["method"]) == ["none"] + ["milp"] * 6 + ["heuristic"] * 6
    assert (saved["tables"] == 30).all() and (saved["flights"] == 900).all()
    milp = saved[saved["method"] == "milp"].set_index("capacity")["pairs_within_1s_per_table"]
    assert [round(milp[c], 1) for c in ("3", "5", "7", "11")] == [25.7, 15.6, 12.1, 7.5]
    assert milp["1"] == 0 and round(saved["pairs_within_1s_per_table"].iloc[0], 1) == 2.2
    share = saved.set_index(["method", "capacity"])["window_start_share"]
    assert round(share["milp", "3"] * 100) == 49 and share["none", "none"] == 0
    # the script, on 2 tables: the same columns, and a one-flight window has no close pair
    passages = _script("passages.py")
    out = tmp_path / "p.csv"
    argv = sys.argv
    sys.argv = ["passages.py", str(out), "2"]
    try:
        passages.main()
    finally:
        sys.argv = argv
    mine = pd.read_csv(out)
    assert list(mine.columns) == list(saved.columns) and len(mine) == len(saved)
    assert (
        mine.set_index(["method", "capacity"]).loc[("milp", "1"), "pairs_within_1s_per_table"] == 0
    )


def test_the_intervention_is_read_as_registered(tables: dict[str, pd.DataFrame]) -> None:
    t = tables["intervention.csv"].set_index(["update", "forced"])
    assert set(t["verdict"]) == {"not the step"}
    assert t["as_probe"][t["control"]].all() and len(t[t["control"]]) == 2
    up = t.loc[("859", 2)]
    assert round(up["nmac_per_fh"], 3) == 0.189 and round(up["moved_share"], 2) == 0.88
    assert up["in_other_interval"] and up["changed_decisions"] == up["forced_decisions"] == 1826
    hold = t.loc[("849", 1)]
    assert round(hold["nmac_per_fh"], 3) == 0.171 and not hold["in_other_interval"]
    assert abs(hold["moved_share"]) < 0.01


def test_the_first_five_advisories_are_as_the_docs_say() -> None:
    seq = pd.read_csv(HERE / "sequence.csv", dtype={"sequence": str})
    got = {(c, s): n for c, s, n in seq.itertuples(index=False)}
    assert got == {
        ("859", "11111"): 402,
        ("849, hold forced", "12111"): 359,
        ("849, hold forced", "21111"): 43,
        ("849", "21111"): 402,
    }

"""``deconflict plan`` end to end through the real console-script entry point."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from tests.cli_helpers import run_cli

COLUMNS = [
    "flight_id",
    "route",
    "scheduled_departure_s",
    "release_s",
    "ground_delay_s",
    "eta_N_1_s",
    "eta_N_2_s",
]


def test_plan_writes_csv_and_figure_and_prints_the_summary(tmp_path, capsys):
    demand = tmp_path / "demand.csv"
    assert (
        run_cli(["demand", "--level", "high", "--seed", "3", "--out", str(demand)], capsys).code
        == 0
    )
    out, fig = tmp_path / "plan.csv", tmp_path / "dcb.png"
    res = run_cli(
        [
            "plan",
            "--scenario",
            "icm-paper-v1",
            "--demand",
            str(demand),
            "--method",
            "milp",
            "--capacity",
            "7",
            "--out",
            str(out),
            "--plot",
            str(fig),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    for text in (
        "mean ground delay",
        "max ground delay",
        "solve time",
        "optimality gap",
        "optimal",
        "N_1",
        "N_2",
    ):
        assert text in res.out
    table = pd.read_csv(out)
    assert list(table.columns) == COLUMNS and len(table) == 30
    assert (table["release_s"] >= table["scheduled_departure_s"]).all()
    np.testing.assert_allclose(
        table["ground_delay_s"], table["release_s"] - table["scheduled_departure_s"], atol=1e-5
    )
    assert table.loc[table["route"] == "C", "eta_N_1_s"].isna().all()
    assert fig.stat().st_size > 10_000


def test_plan_json_heuristic_and_milp_agree_on_the_rules(capsys):
    args = ["plan", "--level", "high", "--seed", "3", "--capacity", "4", "--json"]
    heur = run_cli([*args, "--method", "heuristic"], capsys)
    milp = run_cli([*args, "--method", "milp"], capsys)
    assert heur.code == 0 and milp.code == 0, heur.err + milp.err
    h, m = json.loads(heur.out), json.loads(milp.out)
    assert m["status"] == "optimal" and m["gap"] == 0.0
    assert h["mean_ground_delay_s"] >= m["mean_ground_delay_s"]
    for summary in (h, m):
        assert summary["separation_s"] == 50.0
        for r in summary["resources"]:
            assert r["peak_after"] <= r["capacity"] == 4 and r["windows_over_capacity"] == 0


def test_bad_input_exits_2_with_one_paragraph(tmp_path, capsys):
    other = tmp_path / "other.csv"
    other.write_text("flight_id,route,scheduled_departure_s\nX1,R9,10\n")
    cases = [
        (["--capacity", "0"], "--capacity must be >= 1"),
        (["--capacity", "3", "--window", "0"], "--window must be in (0, "),
        (["--capacity", "3", "--resource-capacity", "Q_7=2"], "not on any route"),
        (["--capacity", "3", "--resource-capacity", "N_2"], "NAME=C"),
        (["--capacity", "3", "--demand", str(other)], "unknown route 'R9'"),
        (["--method", "milp"], "DCB needs a capacity"),
        (["--method", "separation", "--capacity", "3"], "--capacity does nothing with"),
        (["--method", "magic", "--capacity", "3"], "unknown strategic method"),
        (["--capacity", "3", "--eta-mode", "exact"], "unknown ETA mode"),
    ]
    for extra, message in cases:
        res = run_cli(["plan", *extra], capsys)
        assert res.code == 2, (extra, res.out, res.err)
        assert message in res.err and "Traceback" not in res.err, (extra, res.err)


def test_simulate_uses_the_registered_dcb_planners(tmp_path, capsys):
    for method in ("milp", "heuristic"):
        res = run_cli(
            [
                "simulate",
                "--strategic",
                method,
                "--capacity",
                "7",
                "--runs",
                "2",
                "--json",
                "--out",
                str(tmp_path / method),
            ],
            capsys,
        )
        assert res.code == 0, res.err
        summary = json.loads(res.out)
        assert summary["ground_delay_s"] > 30  # DCB at C = 7 delays far more than Δ alone


def test_formula_flight_ids_never_reach_plan_csv(tmp_path, capsys):
    demand = tmp_path / "demand.csv"
    demand.write_text(
        'flight_id,route,scheduled_departure_s\nU1,U,0\n"=HYPERLINK(""http://x"")",D,5\n'
    )
    out = tmp_path / "plan.csv"
    res = run_cli(
        ["plan", "--demand", str(demand), "--method", "separation", "--out", str(out)], capsys
    )
    assert res.code == 2 and "Traceback" not in res.err
    assert "line 3: flight_id '=HYPERLINK" in res.err and "starts with '='" in res.err
    assert not out.exists()


def test_plan_csv_writes_formula_like_cells_as_text(tmp_path):
    from deconflict.strategic.table import write_plan_csv

    table = pd.DataFrame(
        {"flight_id": ["=1+1", "+A", "-B", "@C", "\tD", "ok"], "route": ["U"] * 6, "x": [0.5] * 6}
    )
    write_plan_csv(table, tmp_path / "plan.csv")
    back = pd.read_csv(tmp_path / "plan.csv", keep_default_na=False)
    assert list(back["flight_id"]) == ["'=1+1", "'+A", "'-B", "'@C", "'\tD", "ok"]
    assert list(back["x"]) == [0.5] * 6
    assert table["flight_id"][0] == "=1+1"  # the caller's table is left alone

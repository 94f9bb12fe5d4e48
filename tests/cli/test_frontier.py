"""``deconflict experiment strategic-frontier`` end to end on a tiny grid (2 runs, high demand)."""

from __future__ import annotations

import pandas as pd
import pytest

from tests.cli_helpers import run_cli

PLANNERS = """
[[planner]]
label = "spacing 15 s + C=7"
family = "spacing + DCB"
method = "heuristic"
capacity = 7
min_spacing_s = 15.0
"""

TINY = [
    "experiment",
    "strategic-frontier",
    "--levels",
    "high",
    "--tactical",
    "none",
    "--capacities",
    "4",
    "--spacings",
    "15",
    "--distances",
    "300",
    "--runs",
    "2",
    "--workers",
    "1",
]


def best_of(frontier: pd.DataFrame) -> pd.DataFrame:
    """frontier_best.csv recomputed from frontier.csv: per basis and group, the least delay
    among the points that meet the TLS, else the lowest upper bound (least delay on a tie)."""
    rows = []
    for basis in ("default", "paper"):
        for (level, noise, tactical), g in frontier.groupby(["level", "uncertainty", "tactical"]):
            meets = g[g[f"tls_verdict_{basis}"] == "meets"]
            if len(meets):
                pick = meets.loc[meets["ground_delay_s"].idxmin()]
                status = "meets"
            else:
                upper = g[f"mac_est_upper95_per_100k_fh_{basis}"]
                tied = g[upper == upper.min()]
                pick, status = tied.loc[tied["ground_delay_s"].idxmin()], "none meets"
            rows.append((basis, level, noise, tactical, status, pick["planner"]))
    return pd.DataFrame(rows, columns=["basis", "level", "uncertainty", "tactical", "status", "p"])


def test_tiny_frontier_tables_best_seed_and_resume(tmp_path, capsys):
    planners = tmp_path / "planners.toml"
    planners.write_text(PLANNERS, encoding="utf-8")
    out = tmp_path / "frontier"
    res = run_cli([*TINY, "--planners", str(planners), "--out", str(out)], capsys)
    assert res.code == 0, res.err + res.out
    for name in ("frontier.csv", "frontier_best.csv", "frontier_high.png", "episodes.csv"):
        assert (out / name).is_file(), name

    frontier = pd.read_csv(out / "frontier.csv")
    labels = ["DCB C=4", "spacing 15 s", "conflict-free 300 m", "spacing 15 s + C=7"]
    assert len(frontier) == len(labels) * 2 and set(frontier["runs"]) == {2}
    assert sorted(set(frontier["planner"])) == sorted(labels)
    assert set(frontier["uncertainty"]) == {"none", "departures normal(0, 15 s), speed ±3%"}
    for basis in ("default", "paper"):
        assert frontier[f"tls_verdict_{basis}"].isin({"meets", "fails", "undecided"}).all()
    # the file's planner is flown with its own options (another configuration key)
    added = frontier[frontier["planner"] == "spacing 15 s + C=7"]["config"]
    assert added.str.contains("capacity=7").all()
    assert added.str.contains("strategic.min_spacing_s=15.0").all()
    # conflict-free, no tactical method, no uncertainty: no encounter below D = 300 m, so none
    # below the NMAC distance either
    free = frontier[
        (frontier["planner"] == "conflict-free 300 m") & (frontier["uncertainty"] == "none")
    ]
    assert free["tls_nmac_count_default"].item() == 0

    best = pd.read_csv(out / "frontier_best.csv")
    expected = best_of(frontier)
    got = best.rename(columns={"planner": "p"})[expected.columns]
    key = ["basis", "level", "uncertainty", "tactical"]
    pd.testing.assert_frame_equal(
        got.sort_values(key).reset_index(drop=True),
        expected.sort_values(key).reset_index(drop=True),
    )
    merged = best.merge(frontier, on=["level", "uncertainty", "tactical", "planner"])
    assert (merged["ground_delay_s_x"] == merged["ground_delay_s_y"]).all()

    # The same command again: nothing computed, tables unchanged.
    episodes, table = (out / "episodes.csv").read_bytes(), (out / "frontier.csv").read_bytes()
    again = run_cli([*TINY, "--planners", str(planners), "--out", str(out)], capsys)
    assert again.code == 0, again.err + again.out
    assert (out / "episodes.csv").read_bytes() == episodes
    assert (out / "frontier.csv").read_bytes() == table

    # Same seed, another folder and a smaller grid: the same numbers at the common points.
    part = [*TINY[:7], "none", *TINY[8:11], "none", *TINY[12:]]
    other = run_cli([*part, "--out", str(tmp_path / "other")], capsys)
    assert other.code == 0, other.err + other.out
    small = pd.read_csv(tmp_path / "other" / "frontier.csv")
    assert set(small["planner"]) == {"spacing 15 s"}
    same = frontier[frontier["planner"] == "spacing 15 s"].reset_index(drop=True)
    # (a column with NaN in the larger table reads back as float: compare values, not dtypes)
    pd.testing.assert_frame_equal(small, same, check_dtype=False)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--spacings", "0"], "--spacings"),
        (["--spacings", "ten"], "--spacings"),
        (["--distances", "-5"], "--distances"),
        (["--distances", "inf"], "--distances"),
        (["--capacities", "0-3"], "--capacities"),
        (["--capacities", "5-2"], "--capacities"),
        (["--levels", "huge"], "demand level 'huge'"),
        (["--tactical", "ml"], "tactical method 'ml'"),
        (["--runs", "0"], "--runs"),
        (["--departure-error", "normal:-1"], "--departure-error"),
        (["--speed-factor-sd", "nan"], "--speed-factor-sd"),
        (["--capacities", "none", "--spacings", "none", "--distances", "none"], "no strategic"),
    ],
)
def test_bad_options_exit_2_naming_them(args, needle, tmp_path, capsys):
    out = tmp_path / "frontier"
    res = run_cli([*TINY, *args, "--out", str(out)], capsys)
    assert res.code == 2, res.err + res.out
    assert needle in " ".join(res.err.split())
    assert "Traceback" not in res.err and not (out / "episodes.csv").exists()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('[[planner]]\nlabel = "x"\nmethod = "heuristic"\nquantile = 0.9\n', "'quantile'"),
        ('[[planner]]\nlabel = "x"\nmethod = "warp"\n', "'warp'"),
        ('[[planner]]\nlabel = "x"\nmethod = "milp"\nmin_distance_m = 5.0\n', "--min-distance"),
        ('[[planner]]\nlabel = "x"\nmethod = "heuristic"\nmin_spacing_s = 0.0\n', "min_spacing"),
        ('[[planner]]\nmethod = "heuristic"\n', "needs a label"),
        ('[[planner]]\nlabel = "DCB C=4"\nmethod = "milp"\ncapacity = 2\n', "two planners"),
        ("planner = 3\n", "[[planner]] tables"),
    ],
)
def test_bad_planners_file_exits_2_naming_the_entry(text, needle, tmp_path, capsys):
    path = tmp_path / "planners.toml"
    path.write_text(text, encoding="utf-8")
    res = run_cli([*TINY, "--planners", str(path), "--out", str(tmp_path / "f")], capsys)
    assert res.code == 2, res.err + res.out
    assert needle in " ".join(res.err.split())

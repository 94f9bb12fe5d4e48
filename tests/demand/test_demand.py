"""Demand generators and CSV files: shapes, levels, round trip, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from deconflict.airspace import load_scenario
from deconflict.demand import (
    DEMAND_LEVELS_S,
    GENERATORS,
    generate_schedule,
    load_schedule,
    resolve_interval_s,
    save_schedule,
)
from deconflict.errors import InputError
from tests.cli_helpers import run_cli

NET = load_scenario("icm-paper-v1")


@pytest.mark.parametrize("generator", sorted(GENERATORS))
def test_generators_give_ten_sorted_flights_per_route(generator):
    sched = generate_schedule(NET, np.random.default_rng(1), generator=generator, interval_s=60.0)
    assert len(sched) == 30
    for r in range(3):
        t = sched.scheduled_departure_s[sched.route == r]
        assert len(t) == 10
        assert np.all(np.diff(t) >= 0) and np.all(t >= 0)
    assert set(np.round(sched.cruise_speed_mps / 0.514444)) <= {64, 66, 68, 70}


def test_beta_generator_spans_n_lambda():
    # Beta(2, 4) has mean 1/3: over many draws the mean departure is 10·λ/3.
    rng = np.random.default_rng(0)
    times = np.concatenate(
        [generate_schedule(NET, rng, interval_s=30.0).scheduled_departure_s for _ in range(300)]
    )
    assert times.max() <= 300.0
    assert times.mean() == pytest.approx(100.0, rel=0.03)


def test_levels_and_custom_interval():
    assert resolve_interval_s("medium", None) == DEMAND_LEVELS_S["medium"] == 60.0
    assert resolve_interval_s("low", 45.0) == 45.0
    with pytest.raises(InputError, match="unknown demand level"):
        resolve_interval_s("extreme", None)
    with pytest.raises(InputError, match="must be > 0"):
        resolve_interval_s(None, -1.0)


def test_csv_round_trip(tmp_path):
    sched = generate_schedule(NET, np.random.default_rng(3))
    save_schedule(sched, NET, tmp_path / "d.csv")
    back = load_schedule(tmp_path / "d.csv", NET)
    order = np.argsort(sched.flight_id)
    back_order = np.argsort(back.flight_id)
    np.testing.assert_array_equal(sched.flight_id[order], back.flight_id[back_order])
    np.testing.assert_array_equal(sched.route[order], back.route[back_order])
    np.testing.assert_allclose(
        sched.scheduled_departure_s[order], back.scheduled_departure_s[back_order]
    )
    np.testing.assert_allclose(sched.cruise_speed_mps[order], back.cruise_speed_mps[back_order])


def test_csv_without_speeds_draws_them_per_episode(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("flight_id,route,scheduled_departure_s\nA1,U,0\nA2,C,10.5\n")
    sched = load_schedule(path, NET)
    assert sched.cruise_speed_mps is None
    filled = sched.with_cruise_speeds(NET, np.random.default_rng(0))
    assert filled.cruise_speed_mps is not None and len(filled.cruise_speed_mps) == 2


HEADER = "flight_id,route,scheduled_departure_s\n"
BAD = {
    "missing column": ("flight_id,route\nA,U\n", "line 1: missing column 'scheduled_departure_s'"),
    "unknown route": (HEADER + "A,U,0\nB,Z,5\n", "line 3: unknown route 'Z'"),
    "negative time": (
        HEADER + "A,U,-4\n",
        "line 2: scheduled_departure_s must be a time >= 0 s",
    ),
    "non-numeric time": (
        HEADER + "A,U,soon\n",
        "line 2: scheduled_departure_s 'soon' is not a plain decimal number",
    ),
    "duplicate id": (
        HEADER + "A,U,0\nA,D,3\n",
        "line 3: duplicate flight_id 'A' (first on line 2)",
    ),
    "empty": ("", "the demand file is empty"),
    "header only": (HEADER, "has a header but no flights"),
    "speed outside envelope": (
        "flight_id,route,scheduled_departure_s,cruise_speed_kt\nA,U,0,90\n",
        "line 2: cruise_speed_kt 90 lies outside",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_demand_files(tmp_path, case):
    text, message = BAD[case]
    path = tmp_path / "demand.csv"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        load_schedule(path, NET)
    assert message in str(err.value)
    assert str(path) in str(err.value)


@pytest.mark.parametrize("case", ["unknown route", "empty", "duplicate id"])
def test_bad_demand_cli_exit_2(tmp_path, capsys, case):
    path = tmp_path / "demand.csv"
    path.write_text(BAD[case][0])
    res = run_cli(
        ["simulate", "--demand", str(path), "--runs", "1", "--out", str(tmp_path / "r")], capsys
    )
    assert res.code == 2
    assert "Traceback" not in res.err and "demand.csv" in res.err


def test_demand_command_writes_csv(tmp_path: Path, capsys):
    out = tmp_path / "demand.csv"
    res = run_cli(["demand", "--level", "high", "--seed", "3", "--out", str(out)], capsys)
    assert res.code == 0
    assert len(load_schedule(out, NET)) == 30


SPEED_HEADER = "flight_id,route,scheduled_departure_s,cruise_speed_kt\n"
HOSTILE = {
    "underscore in a time": (
        HEADER + "A,U,4_2.391\n",
        "line 2: scheduled_departure_s '4_2.391' is not a plain decimal",
    ),
    "inf time": (
        HEADER + "A,U,inf\n",
        "line 2: scheduled_departure_s 'inf' is not a plain decimal",
    ),
    "nan speed": (
        SPEED_HEADER + "A,U,0,nan\n",
        "line 2: cruise_speed_kt 'nan' is not a plain decimal",
    ),
    "hex time": (
        HEADER + "A,U,0x10\n",
        "line 2: scheduled_departure_s '0x10' is not a plain decimal",
    ),
    "non-ASCII digits": (
        HEADER + "A,U,\u0664\u0662\n",
        "line 2: scheduled_departure_s '\\u0664\\u0662' is not",
    ),
    "1e999 overflows": (HEADER + "A,U,1e999\n", "line 2: scheduled_departure_s 1e999 is too large"),
    "departure after 30 days": (HEADER + "A,U,1e300\n", "at most 2592000 s (30 days)"),
    "speed 1e-9 kt": (
        SPEED_HEADER + "A,U,0,1e-9\n",
        "line 2: cruise_speed_kt 1e-9 lies outside the aircraft envelope [10, 70] kt",
    ),
    "duplicated route column": (
        "flight_id,route,route,scheduled_departure_s\nA,U,D,0\n",
        "line 1: column 'route' appears twice (columns 2 and 3)",
    ),
    "unknown column": (
        "flight_id,route,scheduled_departure_s,gate\nA,U,0,7\n",
        "line 1: unknown column 'gate'; the header must contain",
    ),
    "unnamed column": (
        "flight_id,route,scheduled_departure_s,\nA,U,0,\n",
        "line 1: column 4 has no name",
    ),
    "NUL in flight id": (HEADER + "A\x00B,U,0\n", "holds a NUL byte at line 2, column 2"),
    "control character in flight id": (
        HEADER + "A\x1bB,U,0\n",
        "line 2: flight_id 'A\\x1bB' contains the control character U+001B",
    ),
    "zero-width space in flight id": (
        HEADER + "A\u200bB,U,0\n",
        "contains the control character U+200B",
    ),
    "line separator in flight id": (
        HEADER + "A\u2028B,U,0\n",
        "contains the control character U+2028",
    ),
    "flight id of 65 characters": (
        HEADER + "F" * 65 + ",U,0\n",
        "line 2: flight_id 'FFFFFFFFFFFFFFFFFFFF...' has 65 characters",
    ),
    "=HYPERLINK flight id": (
        HEADER + '"=HYPERLINK(""http://x"",""y"")",U,0\n',
        "line 2: flight_id '=HYPERLINK",
    ),
    "+ flight id": (HEADER + "+1,U,0\n", "flight_id '+1' starts with '+'"),
    "- flight id": (HEADER + "-2+3,U,0\n", "flight_id '-2+3' starts with '-'"),
    "@ flight id": (HEADER + "@SUM(A1),U,0\n", "flight_id '@SUM(A1)' starts with '@'"),
    "unterminated quote": (HEADER + 'A,U,0\n"B,U,1\n', "not valid CSV"),
    "field beyond the csv limit": (HEADER + "A,U," + "1" * 200_000 + "\n", "line 2: not valid CSV"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_demand_values_are_rejected_by_name(tmp_path, case):
    text, message = HOSTILE[case]
    path = tmp_path / "demand.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as err:
        load_schedule(path, NET)
    assert message in str(err.value)
    assert str(err.value).startswith(f"{path}: ")


ENCODED = {
    "latin-1": (
        (HEADER + "Aé,U,0\n").encode("latin-1"),
        "not UTF-8 text: byte 0xe9 at line 2, column 2",
    ),
    "utf-16": ((HEADER + "A,U,0\n").encode("utf-16"), "is UTF-16 (or UTF-32) encoded"),
    "binary": (bytes(range(256)), "holds a NUL byte at line 1, column 1"),
}


@pytest.mark.parametrize("case", sorted(ENCODED))
def test_demand_files_that_are_not_utf8_exit_2(tmp_path, capsys, case):
    data, message = ENCODED[case]
    path = tmp_path / "demand.csv"
    path.write_bytes(data)
    res = run_cli(["plan", "--demand", str(path), "--method", "separation"], capsys)
    assert res.code == 2 and "Traceback" not in res.err
    assert message in " ".join(res.err.split()) and "demand.csv" in res.err


def test_a_utf8_bom_is_accepted(tmp_path):
    text = "flight_id,route,scheduled_departure_s,cruise_speed_kt\nA1,U,0,64\nA2,C,10.5,70\n"
    plain, bom = tmp_path / "plain.csv", tmp_path / "bom.csv"
    plain.write_text(text, encoding="utf-8")
    bom.write_text(text, encoding="utf-8-sig")
    assert bom.read_bytes().startswith(b"\xef\xbb\xbf")
    a, b = load_schedule(plain, NET), load_schedule(bom, NET)
    assert list(b.flight_id) == list(a.flight_id) == ["A1", "A2"]
    np.testing.assert_array_equal(b.scheduled_departure_s, a.scheduled_departure_s)
    np.testing.assert_array_equal(b.cruise_speed_mps, a.cruise_speed_mps)


def test_plain_decimal_forms_still_load(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text(HEADER + "A1,U,+1.5e2\nA2,U,.5\nA3,U,7.\nA 4,U, 12 \n", encoding="utf-8")
    sched = load_schedule(path, NET)
    assert sorted(sched.scheduled_departure_s) == [0.5, 7.0, 12.0, 150.0]
    assert "A 4" in list(sched.flight_id)

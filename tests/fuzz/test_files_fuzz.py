"""Fuzz the file boundary: malformed network and demand files through the real CLI.

Every generated file is broken on purpose — one hostile value, a wrong encoding, a stray
byte, a damaged header — and goes through ``deconflict simulate`` / ``plan`` /
``scenario show`` in-process. Each must end in exit 2 with one message that names the
file (and the field, where the damage is in one field), never in a traceback and never in
a run on silently wrong data.

Hypothesis runs derandomized (the same examples on every machine) without a deadline; the
example counts below add up to well over 200 network files and 200 demand files.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, note, settings
from hypothesis import strategies as st

from tests.cli_helpers import run_cli
from tests.factories import tiny_network_toml

FUZZ = settings(
    max_examples=50,
    derandomize=True,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

NETWORK = tiny_network_toml("fuzz", "[60, 64]")
LATLON = """\
name = "fuzz-latlon"
[aircraft]
cruise_speeds_kt = [60]
min_speed_kt = 10
max_speed_kt = 70
speed_step_kt = 5
acceleration_mps2 = 3.5
[waypoints]
A = { lat = 30.0, lon = -90.0 }
M = { lat = 30.0, lon = -89.98 }
Z = { lat = 30.0, lon = -89.96 }
[routes]
R1 = ["A", "M", "Z"]
"""
DEMAND_HEADER = ["flight_id", "route", "scheduled_departure_s", "cruise_speed_kt"]
DEMAND_ROWS = [
    ["U000", "U", "0", "64"],
    ["D000", "D", "12.5", "66"],
    ["C000", "C", "30", "70"],
    ["U001", "U", "95.25", "68"],
]

SAFE = st.text("ABCXYZabcxyz0123456789_", min_size=1, max_size=6)
INVISIBLE = st.sampled_from(
    ["\x00", "\x01", "\x07", "\x1b", "\x7f", "\x85", "\u200b", "\u202e", "\u2028", "\ufeff"]
)


# --- generated hostile values -------------------------------------------------------


def _bad_number(lo: float, hi: float) -> st.SearchStrategy[str]:
    """TOML literals that are valid TOML but not a finite number in [lo, hi]."""
    numbers = st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).filter(lambda x: not lo <= x <= hi),
        st.integers().filter(lambda x: not lo <= x <= hi),
        st.integers(min_value=309, max_value=400).map(lambda n: "9" * n),
    )
    others = st.sampled_from(
        ['"12"', "true", "[]", "{}", "[1, 2]", "1979-05-27", "'x'", "inf", "-inf", "nan", "1e999"]
    )
    return st.one_of(numbers.map(str), others)


def _toml_key(text: str) -> str:
    """``text`` as a TOML quoted key (every character a TOML basic string may not hold escaped)."""
    out = []
    for ch in text:
        if ch in '"\\' or ord(ch) < 0x20 or 0x7F <= ord(ch) <= 0x9F or ch in "\u2028\u202e":
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _bad_id(*, padded: bool) -> st.SearchStrategy[str]:
    """Ids that break :func:`check_id`: invisible characters, formula prefixes, too long."""
    inside = st.builds(lambda a, c, b: a + c + b, SAFE, INVISIBLE, SAFE)
    formula = st.builds(lambda p, r: p + r, st.sampled_from("=+-@"), st.text(max_size=12))
    long = st.text("ABCxyz019", min_size=65, max_size=90)
    options = [inside, formula, long]
    if padded:  # a CSV reader strips cells, a TOML key is taken as written
        options.append(st.builds(lambda a, s: s + a, SAFE, st.sampled_from([" ", "\t", "  "])))
        options.append(st.builds(lambda a, s: a + s, SAFE, st.sampled_from([" ", "\u3000"])))
    return st.one_of(*options).filter(lambda s: "\x00" not in s or padded)


NETWORK_FIELDS: list[tuple[str, str, Callable[[str], str], st.SearchStrategy[str]]] = [
    # (template, field named in the message, how the bad value replaces it, bad values)
    ("cruise_speeds_kt = [60, 64]", "aircraft.cruise_speeds_kt",
     lambda v: f"cruise_speeds_kt = [60, {v}]", _bad_number(1, 500)),
    ("min_speed_kt = 10", "aircraft.min_speed_kt",
     lambda v: f"min_speed_kt = {v}", _bad_number(1, 500)),
    ("max_speed_kt = 70", "aircraft.max_speed_kt",
     lambda v: f"max_speed_kt = {v}", _bad_number(1, 500)),
    ("speed_step_kt = 5", "aircraft.speed_step_kt",
     lambda v: f"speed_step_kt = {v}", _bad_number(0.1, 500)),
    ("acceleration_mps2 = 3.5", "aircraft.acceleration_mps2",
     lambda v: f"acceleration_mps2 = {v}", _bad_number(0.01, 50)),
    ("M = { x_m = 2000", "waypoints.M.x_m",
     lambda v: f"M = {{ x_m = {v}", _bad_number(-1e6, 1e6)),
    ("B = { x_m = 0, y_m = 2000 }", "waypoints.B.y_m",
     lambda v: f"B = {{ x_m = 0, y_m = {v} }}", _bad_number(-1e6, 1e6)),
    ("capacity = 3", "resources.M.capacity",
     lambda v: f"capacity = {v}", st.one_of(_bad_number(1, 10_000), st.just("2.0"))),
    ('R2 = ["B", "M", "Z"]', "route id",
     lambda v: f'{_toml_key(v)} = ["B", "M", "Z"]', _bad_id(padded=True)),
    ('name = "fuzz"', "'name'",
     lambda v: f"name = {_toml_key(v)}",
     st.one_of(st.builds(lambda a, c, b: a + c + b, SAFE, INVISIBLE, SAFE), st.just(""))),
]  # fmt: skip
LATLON_FIELDS: list[tuple[str, str, Callable[[str], str], st.SearchStrategy[str]]] = [
    ("M = { lat = 30.0", "waypoints.M.lat", lambda v: f"M = {{ lat = {v}", _bad_number(-90, 90)),
    ("lon = -89.96", "waypoints.Z.lon", lambda v: f"lon = {v}", _bad_number(-180, 180)),
]


def _check(res, path: Path, field: str | None = None) -> None:
    """Exit 2, one message naming the file (and the field), no traceback."""
    text = " ".join(res.err.split())
    assert res.code == 2, (res.code, res.err[-2000:])
    assert "Traceback" not in res.out + res.err, res.err[-2000:]
    assert text.startswith("error: ") and str(path) in text, text
    if field is not None:
        assert field in text, (field, text)


NETWORK_COMMANDS = st.sampled_from(
    [
        ["simulate", "--runs", "1", "--scenario"],
        ["plan", "--method", "separation", "--scenario"],
        ["scenario", "show"],
    ]
)


def _run_network(tmp_path: Path, capsys, command: list[str], data: bytes):
    path = tmp_path / "bad.toml"
    path.write_bytes(data)
    extra = ["--out", str(tmp_path / "run")] if command[0] == "simulate" else []
    return path, run_cli([*command, str(path), *extra], capsys)


# --- network files -----------------------------------------------------------------


@settings(FUZZ, max_examples=120)
@given(case=st.data(), command=NETWORK_COMMANDS)
def test_a_hostile_value_in_a_network_file_is_named(tmp_path, capsys, case, command):
    fields = NETWORK_FIELDS + LATLON_FIELDS
    k = case.draw(st.integers(0, len(fields) - 1), label="field")
    template, field, put, values = fields[k]
    base = LATLON if k >= len(NETWORK_FIELDS) else NETWORK
    value = case.draw(values, label="value")
    text = base.replace(template, put(value), 1)
    note(text)
    path, res = _run_network(tmp_path, capsys, command, text.encode())
    _check(res, path, field)


@settings(FUZZ, max_examples=30)
@given(bad=_bad_id(padded=True), command=NETWORK_COMMANDS)
def test_a_hostile_waypoint_id_is_named(tmp_path, capsys, bad, command):
    key = _toml_key(bad)
    text = NETWORK.replace("A = {", f"{key} = {{").replace('["A",', f"[{key},")
    path, res = _run_network(tmp_path, capsys, command, text.encode())
    _check(res, path, "waypoint id")


def _insert(data: bytes, at: int, byte: bytes) -> bytes:
    at = at % (len(data) + 1)
    return data[:at] + byte + data[at:]


BYTE_DAMAGE = st.one_of(
    st.tuples(st.just("nul"), st.integers(0, 10_000), st.just(b"\x00")),
    st.tuples(st.just("byte"), st.integers(0, 10_000), st.binary(min_size=1, max_size=1)),
    st.tuples(
        st.just("encoding"), st.just(0), st.sampled_from([b"utf-16", b"utf-16-be", b"utf-32"])
    ),
    st.tuples(st.just("latin-1"), st.integers(0, 3), st.just(b"")),
    st.tuples(st.just("binary"), st.just(0), st.binary(max_size=64)),
)


def _damage(text: str, how: tuple[str, int, bytes]) -> bytes:
    kind, at, extra = how
    if kind == "nul":
        return _insert(text.encode(), at, extra)
    if kind == "byte":  # a byte >= 0x80 between ASCII bytes is never valid UTF-8
        return _insert(text.encode(), at, bytes([extra[0] | 0x80]))
    if kind == "encoding":
        return text.encode(extra.decode())
    if kind == "latin-1":
        lines = text.splitlines(keepends=True)
        lines.insert(at + 1, "# réseau d'essai, ©\n" if text.startswith("name") else "é,U,1,64\n")
        return "".join(lines).encode("latin-1")
    return b"\x89" + extra  # 0x89 never starts a UTF-8 character


@settings(FUZZ, max_examples=60)
@given(how=BYTE_DAMAGE, command=NETWORK_COMMANDS)
def test_a_network_file_that_is_not_utf8_text_is_refused(tmp_path, capsys, how, command):
    path, res = _run_network(tmp_path, capsys, command, _damage(NETWORK, how))
    _check(res, path)
    assert re.search(r"UTF-8|UTF-16|NUL byte", " ".join(res.err.split()))


@settings(FUZZ, max_examples=40)
@given(case=st.data(), command=NETWORK_COMMANDS)
@example(case=None, command=["scenario", "show"]).via("deeply nested")
def test_a_structurally_broken_network_file_is_refused(tmp_path, capsys, case, command):
    if case is None:
        text = NETWORK + "x = " + "[" * 3000 + "]" * 3000 + "\n"
    else:
        cut = NETWORK.index("R1 =")
        text = case.draw(
            st.one_of(
                st.integers(0, cut).map(lambda n: NETWORK[:n]),  # routes never complete
                st.sampled_from(NETWORK.splitlines()[1:])
                .filter(lambda line: "=" in line)
                .map(lambda line: NETWORK + line + "\n"),  # a key given twice
                st.sampled_from(["colour = 1", "[extra]", "routes = 5", "waypoints = []"]).map(
                    lambda line: line + "\n" + NETWORK
                ),
            ),
            label="text",
        )
    note(text)
    path, res = _run_network(tmp_path, capsys, command, text.encode())
    _check(res, path)


# --- demand files --------------------------------------------------------------------


def _csv(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


DEMAND_COMMANDS = st.sampled_from(
    [["simulate", "--runs", "1", "--demand"], ["plan", "--method", "separation", "--demand"]]
)


def _run_demand(tmp_path: Path, capsys, command: list[str], data: bytes):
    path = tmp_path / "bad.csv"
    path.write_bytes(data)
    extra = ["--out", str(tmp_path / "run")] if command[0] == "simulate" else []
    return path, run_cli([*command, str(path), *extra], capsys)


_NUMBERISH = re.compile(r"[\s0-9.eE+\-]*")
NOT_A_NUMBER = st.one_of(
    st.sampled_from(
        [
            "4_2.391",
            "inf",
            "-inf",
            "nan",
            "NaN",
            "1e999",
            "0x10",
            "1,5",
            "١٢",
            "",
            " ",
            "1e",
            ".",
            "+",
            "--1",
            "1..2",
            "e5",
            "1e5e5",
            "Infinity",
            "0b101",
            "5j",
        ]
    ),  # fmt: skip
    st.text(st.characters(blacklist_characters="\x00"), min_size=1, max_size=12).filter(
        lambda s: not _NUMBERISH.fullmatch(s)
    ),
)
DEMAND_FIELDS = {
    "flight_id": _bad_id(padded=False),
    "route": st.text(st.characters(blacklist_characters="\x00"), max_size=8).filter(
        lambda s: s.strip() not in {"U", "D", "C"}
    ),
    "scheduled_departure_s": st.one_of(
        NOT_A_NUMBER,
        st.floats(allow_nan=False, allow_infinity=False)
        .filter(lambda x: not 0 <= x <= 30 * 86_400)
        .map(repr),
    ),
    "cruise_speed_kt": st.one_of(
        NOT_A_NUMBER,
        st.floats(allow_nan=False, allow_infinity=False)
        .filter(lambda x: not 10 - 1e-6 <= x <= 70 + 1e-6)
        .map(repr),
    ),
}


@settings(FUZZ, max_examples=130)
@given(
    column=st.sampled_from(DEMAND_HEADER),
    row=st.integers(0, len(DEMAND_ROWS) - 1),
    case=st.data(),
    command=DEMAND_COMMANDS,
)
def test_a_hostile_value_in_a_demand_file_is_named(tmp_path, capsys, column, row, case, command):
    value = case.draw(DEMAND_FIELDS[column], label="value")
    rows = [list(r) for r in DEMAND_ROWS]
    rows[row][DEMAND_HEADER.index(column)] = value
    text = _csv([DEMAND_HEADER, *rows])
    note(text)
    path, res = _run_demand(tmp_path, capsys, command, text.encode())
    _check(res, path, column)
    assert f"line {row + 2}" in res.err or "\n" in value or "\r" in value


@settings(FUZZ, max_examples=60)
@given(how=BYTE_DAMAGE, command=DEMAND_COMMANDS)
def test_a_demand_file_that_is_not_utf8_text_is_refused(tmp_path, capsys, how, command):
    text = _csv([DEMAND_HEADER, *DEMAND_ROWS])
    path, res = _run_demand(tmp_path, capsys, command, _damage(text, how))
    _check(res, path)
    assert re.search(r"UTF-8|UTF-16|NUL byte", " ".join(res.err.split()))


def _header_damage() -> st.SearchStrategy[tuple[list[str], str]]:
    """(header, what the message must name) for a damaged header."""
    n = len(DEMAND_HEADER)
    dup = st.integers(0, n - 1).map(
        lambda i: (DEMAND_HEADER + [DEMAND_HEADER[i]], f"column '{DEMAND_HEADER[i]}' appears twice")
    )
    drop = st.integers(0, 2).map(
        lambda i: (
            DEMAND_HEADER[:i] + DEMAND_HEADER[i + 1 :],
            f"missing column '{DEMAND_HEADER[i]}'",
        )
    )
    unknown = SAFE.filter(lambda s: s not in DEMAND_HEADER).map(
        lambda s: (DEMAND_HEADER + [s], f"unknown column '{s}'")
    )
    typo = st.integers(0, n - 1).map(
        lambda i: (
            [h.upper() if k == i else h for k, h in enumerate(DEMAND_HEADER)],
            f"unknown column '{DEMAND_HEADER[i].upper()}'",
        )
    )
    unnamed = st.just((DEMAND_HEADER + [""], "column 5 has no name"))
    return st.one_of(dup, drop, unknown, typo, unnamed)


@settings(FUZZ, max_examples=40)
@given(damage=_header_damage(), command=DEMAND_COMMANDS)
def test_a_damaged_demand_header_is_named(tmp_path, capsys, damage, command):
    header, message = damage
    rows = [r + [""] * (len(header) - len(r)) for r in DEMAND_ROWS]
    rows = [r[: len(header)] for r in rows]
    path, res = _run_demand(tmp_path, capsys, command, _csv([header, *rows]).encode())
    _check(res, path, message)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("flight_id,route,scheduled_departure_s\nA,U,0,9\n", "line 2: 4 fields"),
        ('flight_id,route,scheduled_departure_s\nA,U,"0\n', "line 2: not valid CSV"),
        ('flight_id,route,scheduled_departure_s\nA,U,"0"1\n', "line 2: not valid CSV"),
        ("flight_id,route,scheduled_departure_s\nA,U,0\nA,D,1\n", "duplicate flight_id 'A'"),
        ("", "the demand file is empty"),
        ("flight_id,route,scheduled_departure_s\n", "has a header but no flights"),
    ],
)
def test_broken_demand_rows_are_refused(tmp_path, capsys, text, message):
    path, res = _run_demand(tmp_path, capsys, ["plan", "--method", "separation", "--demand"],
                            text.encode())  # fmt: skip
    _check(res, path, message)


def test_the_unbroken_files_run(tmp_path, capsys):
    """The fuzz bases themselves are valid, so every failure above is the damage's doing."""
    net = tmp_path / "net.toml"
    net.write_text(NETWORK)
    assert run_cli(["scenario", "show", str(net)], capsys).code == 0
    latlon = tmp_path / "latlon.toml"
    latlon.write_text(LATLON)
    assert run_cli(["scenario", "show", str(latlon)], capsys).code == 0
    demand = tmp_path / "demand.csv"
    demand.write_text(_csv([DEMAND_HEADER, *DEMAND_ROWS]))
    res = run_cli(["plan", "--method", "separation", "--demand", str(demand)], capsys)
    assert res.code == 0, res.err

"""Network files: the built-in scenario, round trips, and every kind of bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from deconflict.airspace import builtin_scenarios, load_network, load_scenario, save_network
from deconflict.errors import InputError
from tests.cli_helpers import run_cli
from tests.factories import tiny_network_toml

GOOD = "\n" + tiny_network_toml()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "net.toml"
    path.write_text(text)
    return path


def test_reference_scenario_geometry():
    net = load_scenario("icm-paper-v1")
    assert "icm-paper-v1" in builtin_scenarios()
    legs = {r.id: r.leg_lengths_m for r in net.routes}
    np.testing.assert_allclose(legs["U"], [3677, 2407, 2407], atol=1.0)
    np.testing.assert_allclose(legs["D"], [3677, 2407, 2407], atol=1.0)
    np.testing.assert_allclose(legs["C"], [2780, 2780], atol=1.0)
    assert net.resource_ids == ("N_1", "N_2")
    # U and D merge at 98° at N_1 (SPEC §1).
    u, d = net.routes[0], net.routes[1]
    a = np.diff(u.xy_m[:2], axis=0)[0]
    b = np.diff(d.xy_m[:2], axis=0)[0]
    angle = np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))
    assert angle == pytest.approx(98.0, abs=0.5)


@pytest.mark.parametrize("name", ["icm-paper-v1"])
def test_round_trip_builtin(tmp_path, name):
    net = load_scenario(name)
    save_network(net, tmp_path / "out.toml")
    back = load_network(tmp_path / "out.toml")
    assert back.route_ids == net.route_ids
    for r0, r1 in zip(net.routes, back.routes, strict=True):
        np.testing.assert_allclose(r0.xy_m, r1.xy_m, atol=1e-6)
    assert back.resources == net.resources
    assert back.aircraft == pytest.approx(net.aircraft) or back.aircraft == net.aircraft


def test_round_trip_xy_with_capacity(tmp_path):
    net = load_network(write(tmp_path, GOOD))
    save_network(net, tmp_path / "again.toml")
    back = load_network(tmp_path / "again.toml")
    assert back.resources[0].capacity == 3
    np.testing.assert_allclose(back.routes[1].xy_m, net.routes[1].xy_m)


BAD = {
    "unknown key": ("colour = 'red'\n" + GOOD, "unknown key 'colour'"),
    "unknown aircraft key": (
        GOOD.replace("speed_step_kt = 5", "speed_step_kt = 5\nturn_rate = 3"),
        "unknown key 'turn_rate' in [aircraft]",
    ),
    "unknown waypoint": (
        GOOD.replace('R2 = ["B", "M", "Z"]', 'R2 = ["B", "Q", "Z"]'),
        "unknown waypoint 'Q'",
    ),
    "route of one point": (
        GOOD.replace('R2 = ["B", "M", "Z"]', 'R2 = ["B"]'),
        "needs an origin and a destination",
    ),
    "duplicate id": (
        GOOD.replace('R2 = ["B", "M", "Z"]', 'R1 = ["B", "M", "Z"]'),
        "may appear only once",
    ),
    "non-numeric coordinate": (
        GOOD.replace("M = { x_m = 2000", 'M = { x_m = "far"'),
        "'waypoints.M.x_m' must be a finite number",
    ),
    "resource off routes": (
        GOOD.replace("M = { capacity = 3 }", "B2 = {}"),
        "resource 'B2' is not a waypoint",
    ),
    "bad capacity": (GOOD.replace("capacity = 3", "capacity = 0"), "capacity' must be an integer"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_network_files_name_file_and_fix(tmp_path, case):
    text, message = BAD[case]
    path = write(tmp_path, text)
    with pytest.raises(InputError) as err:
        load_network(path)
    assert message in str(err.value)
    assert str(path) in str(err.value)


@pytest.mark.parametrize("case", ["unknown waypoint", "duplicate id", "route of one point"])
def test_bad_network_file_cli_exit_2_without_traceback(tmp_path, capsys, case):
    path = write(tmp_path, BAD[case][0])
    res = run_cli(["scenario", "show", str(path)], capsys)
    assert res.code == 2
    assert "Traceback" not in res.err
    assert str(path.name) in res.err


def test_scenario_show_and_plot(tmp_path, capsys):
    res = run_cli(["scenario", "show", "icm-paper-v1", "--plot", str(tmp_path / "map.png")], capsys)
    assert res.code == 0
    assert "N_7 → N_1 → N_2 → N_3" in res.out
    assert (tmp_path / "map.png").stat().st_size > 10_000


def test_unknown_scenario_name(capsys):
    res = run_cli(["scenario", "show", "no-such-thing"], capsys)
    assert res.code == 2
    assert "unknown scenario" in res.err


LATLON = GOOD.replace("A = { x_m = 0, y_m = 0 }", "A = { lat = 30.0, lon = -90.0 }").replace(
    "M = { x_m = 2000, y_m = 0 }\nB = { x_m = 0, y_m = 2000 }\nZ = { x_m = 4000, y_m = 0 }",
    "M = { lat = 30.0, lon = -89.98 }\nB = { lat = 30.02, lon = -90.0 }\n"
    "Z = { lat = 30.0, lon = -89.96 }",
)

HOSTILE = {
    "latitude 130": (
        LATLON.replace("lat = 30.02", "lat = 130"),
        "'waypoints.B.lat' must be between -90 and 90 deg",
    ),
    "longitude 900": (
        LATLON.replace("lon = -89.96", "lon = 900"),
        "'waypoints.Z.lon' must be between -180 and 180 deg",
    ),
    "origin latitude": (
        "origin = { lat = -91, lon = 0 }\n" + LATLON,
        "'origin.lat' must be between -90 and 90",
    ),
    "lat/lon too far apart": (LATLON.replace("lon = -89.96", "lon = -60"), "waypoint 'Z' lies"),
    "coordinate 1e300": (
        GOOD.replace("x_m = 4000", "x_m = 1e300"),
        "'waypoints.Z.x_m' must be between -1000000 and 1000000 m",
    ),
    "coordinate inf": (
        GOOD.replace("x_m = 4000", "x_m = inf"),
        "'waypoints.Z.x_m' must be a finite number",
    ),
    "coordinate nan": (
        GOOD.replace("y_m = 2000", "y_m = nan"),
        "'waypoints.B.y_m' must be a finite number",
    ),
    "integer beyond float": (
        GOOD.replace("x_m = 4000", "x_m = " + "9" * 400),
        "'waypoints.Z.x_m' must be a finite number",
    ),
    "speed 1e-9 kt": (
        GOOD.replace("cruise_speeds_kt = [60]", "cruise_speeds_kt = [1e-9]"),
        "'aircraft.cruise_speeds_kt' must be between 1 and 500 kt",
    ),
    "min speed 1e-9 kt": (
        GOOD.replace("min_speed_kt = 10", "min_speed_kt = 1e-9"),
        "'aircraft.min_speed_kt' must be between 1 and 500 kt",
    ),
    "max speed 1e9 kt": (
        GOOD.replace("max_speed_kt = 70", "max_speed_kt = 1e9"),
        "'aircraft.max_speed_kt' must be between 1 and 500 kt",
    ),
    "tiny speed step": (
        GOOD.replace("speed_step_kt = 5", "speed_step_kt = 1e-9"),
        "'aircraft.speed_step_kt' must be between 0.1 and 500 kt",
    ),
    "huge acceleration": (
        GOOD.replace("acceleration_mps2 = 3.5", "acceleration_mps2 = 1e6"),
        "'aircraft.acceleration_mps2' must be between 0.01 and 50 m/s²",
    ),
    "two waypoints at one place": (
        GOOD.replace("B = { x_m = 0, y_m = 2000 }", "B = { x_m = 2000, y_m = 0.5 }"),
        "route 'R2' has a leg 'B' -> 'M' (positions 1 and 2) only 0.5 m long",
    ),
    "waypoint twice in a row": (
        GOOD.replace('R1 = ["A", "M", "Z"]', 'R1 = ["A", "M", "M", "Z"]'),
        "route 'R1' lists waypoint 'M' twice in a row (positions 2 and 3)",
    ),
    "NUL in waypoint id": (
        GOOD.replace("A = {", '"A\\u0000" = {').replace('["A",', '["A\\u0000",'),
        "waypoint id 'A\\x00' contains the control character U+0000",
    ),
    "bidi override in route id": (
        GOOD.replace("R1 =", '"R\\u202e1" ='),
        "route id 'R\\u202e1' contains the control character U+202E",
    ),
    "formula route id": (GOOD.replace("R1 =", '"=cmd()" ='), "route id '=cmd()' starts with '='"),
    "formula waypoint id": (
        GOOD.replace("A = {", '"@A" = {').replace('["A",', '["@A",'),
        "waypoint id '@A' starts with '@'",
    ),
    "long id": (GOOD.replace("R1 =", "R" * 65 + " ="), "has 65 characters; at most 64"),
    "control character in name": (
        GOOD.replace('name = "tiny"', 'name = "ti\\u0007ny"'),
        "'name' contains the control character U+0007",
    ),
    "capacity 1e9": (
        GOOD.replace("capacity = 3", "capacity = 1_000_000_000"),
        "must be an integer from 1 to 10000",
    ),
    "nested too deeply": (GOOD + "x = " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_network_values_are_rejected_by_name(tmp_path, case):
    text, message = HOSTILE[case]
    path = write(tmp_path, text)
    with pytest.raises(InputError) as err:
        load_network(path)
    assert message in str(err.value)
    assert str(err.value).startswith(f"{path}: ")


ENCODINGS = {
    "latin-1": ("# café\n" + GOOD).encode("latin-1"),
    "utf-16": GOOD.encode("utf-16"),
    "binary": b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR",
    "NUL byte": GOOD.replace("[routes]", "[routes]\x00").encode(),
}
ENCODING_MESSAGES = {
    "latin-1": "the network file is not UTF-8 text: byte 0xe9 at line 1, column 6",
    "utf-16": "the network file is UTF-16 (or UTF-32) encoded: save it as UTF-8",
    "binary": "the network file holds a NUL byte at line 3, column 1",
    "NUL byte": "holds a NUL byte at line",
}


@pytest.mark.parametrize("case", sorted(ENCODINGS))
def test_files_that_are_not_utf8_text_say_so(tmp_path, capsys, case):
    path = tmp_path / "net.toml"
    path.write_bytes(ENCODINGS[case])
    res = run_cli(["scenario", "show", str(path)], capsys)
    assert res.code == 2
    assert "Traceback" not in res.err
    assert ENCODING_MESSAGES[case] in " ".join(res.err.split())


def test_utf8_bom_and_toml_number_syntax_are_accepted(tmp_path):
    plain = load_network(write(tmp_path, GOOD))
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + GOOD.replace("x_m = 4000", "x_m = 4_000").encode())
    bom = load_network(path)
    np.testing.assert_array_equal(bom.routes[0].xy_m, plain.routes[0].xy_m)


def test_the_builtin_scenario_is_inside_every_limit():
    net = load_scenario("icm-paper-v1")
    assert net.min_leg_length_m > 1000
    assert all(abs(w.x_m) < 1e5 and abs(w.y_m) < 1e5 for w in net.waypoints.values())


def test_an_endless_file_is_refused_without_reading_it_all(capsys):
    res = run_cli(["scenario", "show", "/dev/zero"], capsys)
    assert res.code == 2 and "Traceback" not in res.err
    assert "/dev/zero: the network file is larger than 64 MiB" in res.err

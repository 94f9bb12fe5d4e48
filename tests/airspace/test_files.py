"""Network files: the built-in scenario, round trips, and every kind of bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from deconflict.airspace import builtin_scenarios, load_network, load_scenario, save_network
from deconflict.errors import InputError
from tests.cli_helpers import run_cli

GOOD = """
name = "tiny"
[aircraft]
cruise_speeds_kt = [60]
min_speed_kt = 10
max_speed_kt = 70
speed_step_kt = 5
acceleration_mps2 = 3.5
[waypoints]
A = { x_m = 0, y_m = 0 }
M = { x_m = 2000, y_m = 0 }
B = { x_m = 0, y_m = 2000 }
Z = { x_m = 4000, y_m = 0 }
[routes]
R1 = ["A", "M", "Z"]
R2 = ["B", "M", "Z"]
[resources]
M = { capacity = 3 }
"""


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

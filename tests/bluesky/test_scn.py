"""The .scn export without BlueSky: round trip of times, routes and speeds; geography; bad input."""

from __future__ import annotations

import numpy as np
import pytest

from deconflict.airspace import load_scenario
from deconflict.bluesky.export import export_episode
from deconflict.bluesky.geo import GeoFrame, geo_frame, isa, parse_origin, tas_to_cas_mps
from deconflict.bluesky.scn import (
    ScnLine,
    ScnSettings,
    format_scn,
    format_time,
    parse_scn,
    read_flights,
    slot_of,
)
from deconflict.errors import InputError
from deconflict.experiments.experiment import DemandConfig, ExperimentConfig
from deconflict.units import KT_TO_MPS
from tests.cli_helpers import run_cli
from tests.factories import xy_network


def small_config(tactical: str = "none") -> ExperimentConfig:
    return ExperimentConfig(
        demand=DemandConfig(level="high", flights_per_route=3), tactical_method=tactical, seed=3
    )


def test_export_round_trip_times_routes_speeds() -> None:
    cfg = small_config()
    net = cfg.load_network()
    frame = geo_frame(net)
    settings = ScnSettings()
    export = export_episode(cfg, frame, settings)
    flights = read_flights(parse_scn(export.text))
    ep = export.episode
    assert len(flights) == len(ep.schedule) == 9
    for callsign, f in flights.items():
        k = slot_of(callsign)
        # created at the release, never early, to the file's 0.01 s resolution
        assert 0.0 <= f.created_s - ep.release_s[k] < 0.01 + 1e-9
        route = net.routes[int(ep.schedule.route[k])]
        lat, lon = np.array(f.latlon).T
        np.testing.assert_allclose(frame.to_xy(lat, lon), route.xy_m, atol=2e-3)  # [m]
        # the last waypoint deletes it: ADDWPT names waypoints F0001001, F0001002, ...
        assert f.deleted_at == f"{callsign}{len(route.xy_m) - 1:03d}"
        (t, cas_kt), *speed_commands = f.cas_kt
        assert not speed_commands
        cruise = ep.schedule.cruise_speed_mps[k]
        assert cas_kt * KT_TO_MPS == pytest.approx(tas_to_cas_mps(cruise, 121.92), abs=1e-4)
    # set-up first, in BlueSky's order
    commands = [ln.command for ln in parse_scn(export.text)]
    assert commands[:3] == ["CASMACHTHR 0", "ASAS OFF", "RESO OFF"]


def test_export_with_a_policy_carries_its_advisories() -> None:
    export = export_episode(
        small_config("rule"),
        geo_frame(load_scenario("icm-paper-v1")),
        ScnSettings(dt_s=0.5, conflict_detection=True),
    )
    lines = parse_scn(export.text)
    assert [ln.command for ln in lines[:4]] == ["CASMACHTHR 0", "DT 0.5", "ASAS ON", "RESO OFF"]
    spd = [ln for ln in lines if ln.command.startswith("SPD ")]
    assert len(spd) == len(export.advisories) > 0
    for line, adv in zip(spd, sorted(export.advisories, key=lambda a: a.t_s), strict=True):
        assert line.time_s == pytest.approx(adv.t_s)
        assert adv.t_s % 5.0 == pytest.approx(0.0)  # decisions every 5 s
        cas = float(line.command.split()[2]) * KT_TO_MPS
        assert cas == pytest.approx(tas_to_cas_mps(adv.target_mps, 121.92), abs=1e-4)
    flights = read_flights(lines)
    assert sum(len(f.cas_kt) - 1 for f in flights.values()) == len(spd)


def test_times_are_stamped_and_read_back() -> None:
    assert format_time(3725.456) == "01:02:05.46"  # rounded up: never before the release
    assert format_time(10.0) == "00:00:10.00"
    text = format_scn([ScnLine(2.0, "B"), ScnLine(1.0, "A"), ScnLine(2.0, "C")], ["hello"])
    assert text.splitlines()[0] == "# hello"
    assert [(ln.time_s, ln.command) for ln in parse_scn(text)] == [
        (1.0, "A"),
        (2.0, "B"),
        (2.0, "C"),
    ]


def test_a_malformed_line_is_named() -> None:
    with pytest.raises(InputError, match="line 2: 'CRE X'"):
        parse_scn("00:00:01.00>OP\nCRE X\n", source="x.scn")


def test_geo_round_trip_and_airspeed() -> None:
    frame = GeoFrame(30.0, -90.0)
    xy = np.array([[1234.5, -2500.0], [0.0, 0.0]])
    np.testing.assert_allclose(frame.to_xy(*frame.to_latlon(xy)), xy, atol=1e-6)
    assert float(tas_to_cas_mps(30.0, 0.0)) == pytest.approx(30.0, rel=1e-7)
    p, rho = isa(121.92)
    assert float(tas_to_cas_mps(34.0, 121.92)) == pytest.approx(
        34.0 * np.sqrt(rho / 1.225), rel=1e-4
    )


def test_an_xy_network_needs_an_origin() -> None:
    net = xy_network({"A": (0, 0), "B": (3000, 0)}, {"R": ["A", "B"]})
    with pytest.raises(InputError, match="--origin LAT,LON"):
        geo_frame(net)
    assert geo_frame(net, parse_origin("30,-90")) == GeoFrame(30.0, -90.0)
    with pytest.raises(InputError, match="--origin"):
        parse_origin("north")
    with pytest.raises(InputError, match="leave --origin out"):
        geo_frame(load_scenario("icm-paper-v1"), (10.0, 10.0))


def test_cli_export(tmp_path, capsys) -> None:
    out = tmp_path / "f.scn"
    res = run_cli(
        [
            "bluesky",
            "export",
            "--flights-per-route",
            "2",
            "--seed",
            "3",
            "--strategic",
            "milp",
            "--capacity",
            "7",
            "--out",
            str(out),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    assert len(read_flights(parse_scn(out.read_text()))) == 6


def test_cli_export_of_an_xy_network_names_the_option(tmp_path, capsys) -> None:
    from tests.factories import tiny_network_toml

    net = tmp_path / "tiny.toml"
    net.write_text(tiny_network_toml())
    res = run_cli(["bluesky", "export", "-s", str(net), "--out", str(tmp_path / "t.scn")], capsys)
    assert res.code == 2 and "--origin" in res.err
    res = run_cli(
        [
            "bluesky",
            "export",
            "-s",
            str(net),
            "--origin",
            "30,-90",
            "--flights-per-route",
            "1",
            "--out",
            str(tmp_path / "t.scn"),
        ],
        capsys,
    )
    assert res.code == 0, res.err


def test_without_bluesky_the_commands_say_how_to_install(monkeypatch, capsys) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "bluesky", None)  # import fails as when absent
    for command in ("run", "validate"):
        res = run_cli(["bluesky", command, "--runs", "1", "--flights-per-route", "1"], capsys)
        assert res.code == 2
        assert "pip install 'deconflict[bluesky]'" in res.err
        assert len(res.err.strip().splitlines()) <= 2

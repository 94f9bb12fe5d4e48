"""The shipped city ``dfw-city-v1``: rebuilt from its shipped inputs it is the shipped file;
it is as large as issue 13 asks; its OD demand model gives the day it promises."""

from __future__ import annotations

import csv
import json
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from deconflict.airspace import load_scenario
from deconflict.airspace.scenarios import builtin_scenarios, demand_model_path
from deconflict.demand import load_schedule
from deconflict.demand.od import ODDemand, generate_od_schedule, load_od_demand, peak_airborne
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError
from tests.cli_helpers import run_cli

CITY = "dfw-city-v1"
FOLDER = Path(str(resources.files("deconflict.airspace") / "scenarios"))


def test_rebuilding_from_the_shipped_inputs_gives_the_shipped_network(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shipped = (FOLDER / f"{CITY}.toml").read_text(encoding="utf-8")
    out = tmp_path / "city.toml"
    res = run_cli(
        [
            "scenario",
            "build",
            "--vertiports",
            str(FOLDER / f"{CITY}.vertiports.csv"),
            "--routes",
            str(FOLDER / f"{CITY}.routes.csv"),
            "--offset",
            "1000",
            "--name",
            CITY,
            "--description",
            tomllib.loads(shipped)["description"],
            "--out",
            str(out),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    assert out.read_text(encoding="utf-8") == shipped


def test_the_rule_within_40_km_keeping_clear_gives_the_shipped_routes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rule.toml"
    args = ["scenario", "build", "--vertiports", str(FOLDER / f"{CITY}.vertiports.csv")]
    args += ["--within-km", "40", "--offset", "1000", "--skip-close", "--out", str(out)]
    res = run_cli(args, capsys)
    assert res.code == 0, res.err
    assert "DAL - DFW" in " ".join(res.out.split())  # runs past Las Colinas: left out
    built = tomllib.loads(out.read_text(encoding="utf-8"))
    shipped = tomllib.loads((FOLDER / f"{CITY}.toml").read_text(encoding="utf-8"))
    for key in ("routes", "waypoints", "resources"):
        assert built[key] == shipped[key], key


def test_the_city_is_as_large_as_asked_and_its_vertiports_are_where_the_list_says() -> None:
    assert CITY in builtin_scenarios() and f"{CITY}.demand" not in builtin_scenarios()
    net = load_scenario(CITY)
    with (FOLDER / f"{CITY}.vertiports.csv").open(encoding="utf-8") as fh:
        sites = list(csv.DictReader(fh))
    assert len(sites) >= 12
    assert len(net.routes) >= 40 and len(net.resources) >= 20
    for site in sites:  # every vertiport is served and sits at its listed coordinates
        wp = net.waypoints[site["name"]]
        assert (wp.lat, wp.lon) == (float(site["lat"]), float(site["lon"]))
        assert any(r.origin == site["name"] for r in net.routes)
    assert 31.5 < net.origin_latlon[0] < 34.0 and -98.0 < net.origin_latlon[1] < -96.0  # type: ignore[index]
    assert net.min_leg_length_m > 70 * 1852 / 3600  # longer than a 1 s step at top speed


def test_the_city_day_has_2000_flights_in_3_hours_and_150_airborne_at_the_peak(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "day.csv"
    res = run_cli(["scenario", "demand", CITY, "--seed", "4", "--out", str(out)], capsys)
    assert res.code == 0, res.err
    net = load_scenario(CITY)
    day = load_schedule(out, net)
    assert len(day) >= 2000
    assert day.scheduled_departure_s.min() >= 0 and day.scheduled_departure_s.max() < 3 * 3600
    peak, _ = peak_airborne(day, net)
    assert peak >= 150
    model = load_od_demand(demand_model_path(CITY))  # type: ignore[arg-type]
    per_route = np.bincount(day.route, minlength=len(net.routes))
    for (o, d), n in model.flights.items():  # the matrix's counts, exactly
        assert per_route[net.route_ids.index(f"{o}-{d}")] == n
    again = tmp_path / "again.csv"
    assert (
        run_cli(["scenario", "demand", CITY, "--seed", "4", "--out", str(again)], capsys).code == 0
    )
    assert again.read_bytes() == out.read_bytes()


def test_profile_shapes_the_departures() -> None:
    net = load_scenario(CITY)
    route = net.routes[0]
    od = ODDemand(3600.0, (0.0, 1.0, 0.0, 3.0), {(route.origin, route.destination): 4000})
    day = generate_od_schedule(od, net, np.random.default_rng(1))
    counts = np.bincount((day.scheduled_departure_s // 900).astype(int), minlength=4)
    assert counts[0] == 0 and counts[2] == 0
    assert counts[3] / counts[1] == pytest.approx(3.0, rel=0.15)


def test_peak_airborne_of_hand_made_flights() -> None:
    net = load_scenario(CITY)
    length = net.routes[0].length_m
    v = 30.0
    t = length / v  # each flight is airborne for t seconds
    sched = Schedule(
        np.array(["a", "b", "c"], dtype=object),
        np.zeros(3, dtype=np.int64),
        np.array([0.0, t / 2, t]),  # c departs as a arrives: never three at once
        np.full(3, v),
    )
    assert peak_airborne(sched, net) == (2, t / 2)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("duration_s = 10\nprofile = [1]\n[od.DFW]\nQQQ = 3\n", "'od.DFW.QQQ': network"),
        ("duration_s = 10\nprofile = [1]\n[od.DFW]\nLCO = -1\n", "'od.DFW.LCO' must be a whole"),
        ("duration_s = 10\nprofile = [0, 0]\n[od.DFW]\nLCO = 1\n", "'profile' must be"),
        ("duration_s = 0\nprofile = [1]\n[od.DFW]\nLCO = 1\n", "'duration_s' must be"),
        ("duration = 10\nprofile = [1]\n[od.DFW]\nLCO = 1\n", "unknown key 'duration'"),
        ("profile = [1]\n[od.DFW]\nLCO = 1\n", "missing key 'duration_s'"),
    ],
)
def test_bad_demand_models_are_refused_naming_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str
) -> None:
    model = tmp_path / "m.demand.toml"
    model.write_text(text, encoding="utf-8")
    res = run_cli(
        ["scenario", "demand", CITY, "--model", str(model), "--out", str(tmp_path / "d.csv")],
        capsys,
    )
    flat = " ".join(res.err.split())
    assert res.code == 2, res.err
    assert message in flat and str(model) in flat, flat
    assert not (tmp_path / "d.csv").exists()


def test_a_scenario_without_a_demand_model_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    res = run_cli(["scenario", "demand", "icm-paper-v1", "--out", str(tmp_path / "d.csv")], capsys)
    assert res.code == 2 and "has no demand model" in " ".join(res.err.split())
    with pytest.raises(InputError):
        load_od_demand(tmp_path / "missing.toml")


def test_the_city_plans_and_flies_a_short_episode(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # one flight per route (58): the heuristic DCB over all 41 resources, then the rule policy
    res = run_cli(
        [
            "simulate",
            "--scenario",
            CITY,
            "--flights-per-route",
            "1",
            "--runs",
            "1",
            "--strategic",
            "heuristic",
            "--capacity",
            "2",
            "--tactical",
            "rule",
            "--json",
            "--out",
            str(tmp_path / "run"),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    summary = json.loads((tmp_path / "run" / "summary.json").read_text(encoding="utf-8"))
    assert summary["flights"] == 58, summary
    assert summary["ground_delay_s"] > 0  # 58 flights from 15 vertiports wait for their slots

"""``scenario build``: crossings, merges and lateral separation on hand-computed geometry;
rules; bad vertiport and route files (exit 2, naming file and field)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from deconflict.airspace import load_network
from deconflict.airspace.build import BuildOptions, build_network
from deconflict.airspace.network import project_latlon
from deconflict.airspace.vertiports import RouteSpec, Vertiport, routes_hub, routes_within
from deconflict.errors import InputError
from tests.cli_helpers import run_cli

# On the equator a line of constant latitude or longitude projects to a straight line, so
# these crossings are known exactly in degrees.
A, B = Vertiport("A", 0.0, -0.10), Vertiport("B", 0.0, 0.10)
C, D = Vertiport("C", -0.05, 0.02), Vertiport("D", 0.05, 0.02)


def _flat(text: str) -> str:
    return " ".join(text.split())


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_crossing_of_two_straight_corridors_is_found_at_the_right_point() -> None:
    res = build_network("x", (A, B, C, D), (RouteSpec("A", "B"), RouteSpec("C", "D")))
    assert res.crossings == ("X001",)
    x = res.data["waypoints"]["X001"]
    assert x["lat"] == pytest.approx(0.0, abs=1e-7)
    assert x["lon"] == pytest.approx(0.02, abs=1e-7)
    net = res.network
    assert net.routes[0].waypoint_ids == ("A", "X001", "B")
    assert net.routes[1].waypoint_ids == ("C", "X001", "D")
    assert net.resource_ids == ("X001",)
    # A at lon -0.10, crossing at +0.02: 0.12 deg of the equator from A
    expected_m = 6_371_000.0 * math.radians(0.12)
    assert net.routes[0].arc_length_at("X001") == pytest.approx(expected_m, rel=1e-6)
    assert net.routes[1].arc_length_at("X001") == pytest.approx(expected_m * 0.05 / 0.12, rel=1e-6)


def test_a_crossing_near_a_waypoint_snaps_to_it() -> None:
    # C-D passes 20 m from via point M of A-M-B: within the 50 m tolerance, so M is the crossing
    m = Vertiport("M", 0.0, 0.02 + 20 / 111_195)
    res = build_network("x", (A, B, C, D, m), (RouteSpec("A", "B", ("M",)), RouteSpec("C", "D")))
    assert res.crossings == ()
    assert res.network.routes[1].waypoint_ids == ("C", "M", "D")
    assert res.network.resource_ids == ("M",)


def test_routes_joining_at_a_shared_via_point_make_a_merge_resource() -> None:
    m, z = Vertiport("M", 0.0, 0.05), Vertiport("Z", 0.0, 0.15)
    routes = (RouteSpec("A", "Z", ("M",)), RouteSpec("D", "Z", ("M",)), RouteSpec("A", "D"))
    res = build_network("x", (A, D, m, z), routes)
    assert res.merges == ("M",)
    assert "Z" not in res.network.resource_ids  # a vertiport arrival is not a corridor resource
    assert "A" not in res.network.resource_ids


def test_nearly_parallel_corridors_too_close_are_refused_naming_both() -> None:
    # two east-west corridors 300 m apart (0.0027 deg of latitude)
    e, f = Vertiport("E", 0.0027, -0.10), Vertiport("F", 0.0027, 0.10)
    routes = (RouteSpec("A", "B"), RouteSpec("E", "F"))
    with pytest.raises(InputError) as err:
        build_network("x", (A, B, e, f), routes)
    text = str(err.value)
    assert "A-B leg A->B" in text and "E-F leg E->F" in text and "300 m apart" in text
    assert "lateral separation 500 m" in text
    build_network("x", (A, B, e, f), routes, BuildOptions(separation_m=250))  # allowed then
    # ... and 20 deg apart they are not parallel: no complaint at 500 m
    g = Vertiport("G", 0.0027 + 0.2 * math.tan(math.radians(20)), 0.10)
    build_network("x", (A, B, e, g), (RouteSpec("A", "B"), RouteSpec("E", "G")))


def test_both_directions_need_an_offset_and_the_offset_keeps_them_apart() -> None:
    with pytest.raises(InputError, match="B-A leg B->A"):
        build_network("x", (A, B), (RouteSpec("A", "B"), RouteSpec("B", "A")))
    res = build_network(
        "x", (A, B), (RouteSpec("A", "B"), RouteSpec("B", "A")), BuildOptions(offset_m=600)
    )
    ab, ba = res.network.routes
    assert ab.waypoint_ids == ("A", "A-B.1", "A-B.2", "B")
    # the middle legs are parallel, 600 m each side of the line: 1,200 m apart
    assert ab.xy_m[1, 1] - ba.xy_m[1, 1] == pytest.approx(-1200.0, abs=0.02)
    assert ab.xy_m[1, 1] == pytest.approx(-600.0, abs=0.02)  # eastbound keeps right (south)
    assert res.network.resource_ids == ()


def test_rules_within_km_and_hub() -> None:
    far = Vertiport("F", 0.0, 1.0)  # over 100 km from the others
    within = routes_within((A, B, C, far), 25.0)
    pairs = {(r.origin, r.destination) for r in within}
    # A-B is 22.2 km, A-C 14.2 km, B-C 10.0 km; F is far from all
    assert pairs == {(a, b) for a, b in ("AB", "BA", "AC", "CA", "BC", "CB")}
    hub = routes_hub((A, B, C), "C")
    assert [(r.origin, r.destination) for r in hub] == [
        ("C", "A"),
        ("A", "C"),
        ("C", "B"),
        ("B", "C"),
    ]
    with pytest.raises(InputError, match="no two vertiports"):
        routes_within((A, far), 5.0)


VERTIPORTS = "name,lat,lon\nA,0,-0.1\nB,0,0.1\nC,-0.05,0.02\nD,0.05,0.02\n"


def test_cli_builds_a_network_the_loader_reads(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    v = _write(tmp_path / "v.csv", VERTIPORTS)
    r = _write(tmp_path / "r.csv", "origin,destination,via\nA,B,\nC,D,\n")
    out = tmp_path / "n.toml"
    res = run_cli(
        [
            "scenario",
            "build",
            "--vertiports",
            str(v),
            "--routes",
            str(r),
            "--capacity",
            "3",
            "--out",
            str(out),
        ],
        capsys,
    )
    assert res.code == 0, res.err
    net = load_network(out)
    assert net.name == "n" and net.resource_ids == ("X001",)
    assert net.resources[0].capacity == 3
    tri = _write(tmp_path / "tri.csv", "name,lat,lon\nA,0,-0.1\nB,0,0.1\nC,0.1,0\n")
    # A-B is 22.2 km, A-C and B-C 15.7 km: within 16 km links A and B to C only
    args = ["scenario", "build", "--vertiports", str(tri), "--within-km", "16", "--out", str(out)]
    res = run_cli([*args, "--offset", "300"], capsys)
    assert res.code == 0, res.err
    assert {(r.origin, r.destination) for r in load_network(out).routes} == {
        ("A", "C"),
        ("C", "A"),
        ("B", "C"),
        ("C", "B"),
    }
    res = run_cli(args, capsys)  # no offset: A->C and C->A share one line
    assert res.code == 2 and "A-C leg A->C and C-A leg C->A (0 m apart" in _flat(res.err)


@pytest.mark.parametrize(
    ("vertiports", "routes", "message"),
    [
        ("name,lon\nA,0\n", None, "missing column 'lat'"),
        ("name,lat,lon,height\nA,0,0\n", None, "unknown column 'height'"),
        ("name,lat,lon\nA,91,0\nB,0,0\n", None, "line 2: lat 91 of 'A' is outside [-90, 90]"),
        ("name,lat,lon\nA,0,-180.5\nB,0,0\n", None, "line 2: lon -180.5 of 'A' is outside"),
        ("name,lat,lon\nA,0,0\nB,0,1\nA,1,1\n", None, "line 4: duplicate name 'A'"),
        ("name,lat,lon\nA,0,x\n", None, "line 2: lon 'x' is not a plain decimal"),
        (
            "name,lat,lon\nA,0,0\nB,0,0.0001\n",
            "origin,destination\nA,B\n",
            "vertiports 'A' and 'B'",
        ),
        (
            VERTIPORTS,
            "origin,destination\nA,Q\n",
            "line 2: destination 'Q' is not in the vertiport",
        ),
        (
            VERTIPORTS,
            "origin,destination,via\nA,B,C;Q\n",
            "line 2: via 'Q' is not in the vertiport",
        ),
        (VERTIPORTS, "origin,destination\nA,B\nA,B\n", "line 3: route A -> B is listed twice"),
        (VERTIPORTS, "origin,destination\nA,A\n", "origin and destination are both 'A'"),
        (VERTIPORTS, "origin\nA\n", "missing column 'destination'"),
    ],
)
def test_bad_files_exit_2_naming_file_and_field(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    vertiports: str,
    routes: str | None,
    message: str,
) -> None:
    v = _write(tmp_path / "v.csv", vertiports)
    args = ["scenario", "build", "--vertiports", str(v), "--out", str(tmp_path / "n.toml")]
    source = v
    if routes is not None:
        r = _write(tmp_path / "r.csv", routes)
        args += ["--routes", str(r)]
        source = v if message.startswith("vertiports") else r
    else:
        args += ["--hub", "A"]
    res = run_cli(args, capsys)
    text = _flat(res.out + res.err)
    assert res.code == 2, text
    assert message in text, text
    assert str(source) in text, text
    assert "Traceback" not in text
    assert not (tmp_path / "n.toml").exists()


def test_build_needs_exactly_one_route_source(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    v = _write(tmp_path / "v.csv", VERTIPORTS)
    base = ["scenario", "build", "--vertiports", str(v), "--out", str(tmp_path / "n.toml")]
    for extra in ([], ["--hub", "A", "--within-km", "5"]):
        res = run_cli(base + extra, capsys)
        assert res.code == 2 and "exactly one of --routes" in _flat(res.err), res.err
    res = run_cli(base + ["--hub", "Q"], capsys)
    assert res.code == 2 and "--hub 'Q' is not in the vertiport list" in _flat(res.err)
    res = run_cli(base + ["--within-km", "0"], capsys)
    assert res.code == 2 and "--within-km" in _flat(res.err)


def test_crossings_match_brute_force_on_a_grid() -> None:
    # 3 north-south and 3 east-west corridors on the equator: 9 crossings, each at a grid node
    lons, lats = (-0.04, 0.0, 0.04), (-0.04, 0.0, 0.04)
    pts = [Vertiport(f"S{i}", -0.06, lo) for i, lo in enumerate(lons)]
    pts += [Vertiport(f"N{i}", 0.06, lo) for i, lo in enumerate(lons)]
    pts += [Vertiport(f"W{i}", la, -0.06) for i, la in enumerate(lats)]
    pts += [Vertiport(f"E{i}", la, 0.06) for i, la in enumerate(lats)]
    routes = tuple(RouteSpec(f"S{i}", f"N{i}") for i in range(3)) + tuple(
        RouteSpec(f"W{i}", f"E{i}") for i in range(3)
    )
    res = build_network("g", tuple(pts), routes)
    assert len(res.crossings) == 9 and len(res.network.resources) == 9
    got = sorted(
        (round(w["lat"], 6), round(w["lon"], 6))
        for k, w in res.data["waypoints"].items()
        if k.startswith("X")
    )
    assert got == sorted((la, lo) for la in lats for lo in lons)
    xy = project_latlon(np.array([0.0]), np.array([0.04]), *res.network.origin_latlon)  # type: ignore[misc]
    assert any(
        np.allclose(w_xy, xy[0], atol=1e-3)
        for w_xy in ((w.x_m, w.y_m) for w in res.network.waypoints.values())
    )


def test_a_corridor_leaving_back_along_an_arrival_is_head_on() -> None:
    # P -> W arrives at W from the west; W -> Q leaves W westward to 100 m north of P
    p, w = Vertiport("P", 0.0, -0.05), Vertiport("W", 0.0, 0.05)
    q = Vertiport("Q", 100 / 111_195, -0.05)
    with pytest.raises(InputError, match=r"P-W leg P->W and W-Q leg W->Q \(100 m apart"):
        build_network("x", (p, w, q), (RouteSpec("P", "W"), RouteSpec("W", "Q")))
    # a merge (both arriving at W) at the same small angle is fine
    build_network("x", (p, w, q), (RouteSpec("P", "W"), RouteSpec("Q", "W")))


def test_skip_close_leaves_out_the_pair_that_runs_alongside_another(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # E-F runs 300 m north of A-B: nearest pairs first, A-B is kept and E-F is left out
    v = _write(
        tmp_path / "v.csv", "name,lat,lon\nA,0,-0.1\nB,0,0.1\nE,0.0027,-0.11\nF,0.0027,0.11\n"
    )
    r = _write(tmp_path / "r.csv", "origin,destination\nA,B\nE,F\n")
    out = tmp_path / "n.toml"
    args = ["scenario", "build", "--vertiports", str(v), "--routes", str(r), "--out", str(out)]
    assert run_cli(args, capsys).code == 2
    res = run_cli([*args, "--skip-close"], capsys)
    assert res.code == 0, res.err
    assert "left out 1 pair(s) too close to others: E - F" in _flat(res.out)
    assert load_network(out).route_ids == ("A-B",)

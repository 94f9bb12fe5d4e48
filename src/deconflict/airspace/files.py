"""Network files (TOML): parsing with precise errors, and writing back.

Format (all keys shown; ``description``, ``origin`` and a resource's
``capacity`` are optional)::

    name = "my-network"
    description = "two routes merging at M"
    origin = { lat = 30.0, lon = -90.0 }      # optional projection origin (lat/lon files)

    [aircraft]
    cruise_speeds_kt = [64, 66, 68, 70]
    min_speed_kt = 10
    max_speed_kt = 70
    speed_step_kt = 5
    acceleration_mps2 = 3.5

    [waypoints]                                # either lat/lon [deg] ...
    A = { lat = 30.02, lon = -90.02 }
    # ... or local metres: A = { x_m = 0, y_m = 2000 }

    [routes]                                   # first = origin, last = destination
    R1 = ["A", "M", "Z"]

    [resources]                                # capacity-constrained waypoints
    M = { capacity = 4 }

Besides the format, the file must be UTF-8 text (a byte-order mark is allowed), every
number finite and inside the limits below, and every id a short printable name that
cannot act as a spreadsheet formula (:func:`deconflict.airspace.textfile.check_id`).
Numbers follow TOML (``4_200`` and ``0x10`` are TOML integers; ``inf`` and ``nan`` are
rejected).
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from deconflict.airspace.network import (
    AircraftPerformance,
    Network,
    Resource,
    Route,
    Waypoint,
    project_latlon,
)
from deconflict.airspace.textfile import (
    bad_character,
    check_id,
    number_in,
    read_text,
    reject_unknown,
    shown,
)
from deconflict.errors import InputError
from deconflict.units import KT_TO_MPS

_TOP_KEYS = {"name", "description", "origin", "aircraft", "waypoints", "routes", "resources"}
_AIRCRAFT_KEYS = {
    "cruise_speeds_kt",
    "min_speed_kt",
    "max_speed_kt",
    "speed_step_kt",
    "acceleration_mps2",
}
_LATLON_KEYS = {"lat", "lon"}
_XY_KEYS = {"x_m", "y_m"}
_RESOURCE_KEYS = {"capacity"}

SPEED_RANGE_KT = (1.0, 500.0)
"""Cruise, minimum and maximum speeds a network may give [kt] (UAM: tens of knots)."""
SPEED_STEP_RANGE_KT = (0.1, 500.0)
"""Range of the advisory speed step Δv [kt]."""
ACCELERATION_RANGE_MPS2 = (0.01, 50.0)
"""Range of the longitudinal acceleration limit [m/s²] (50 m/s² is about 5 g)."""
MAX_EXTENT_M = 1_000_000.0
"""Largest |x| or |y| of a waypoint from the frame origin [m]; also bounds the
equirectangular projection's error, which grows with distance from the origin."""
MIN_LEG_M = 1.0
"""Shortest leg a route may have [m]; a shorter one is two waypoints at one place."""
MAX_CAPACITY = 10_000
"""Largest capacity of a resource [flights per DCB window]."""
MAX_NAME_CHARS = 200
"""Longest network name [characters]."""


def load_network(path: str | Path) -> Network:
    """Read a network TOML file.

    Raises:
        InputError: the file is missing, not TOML, or breaks the format; the
            message names the file, the key and what to change.
    """
    path = Path(path)
    text = read_text(path, "network file")
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise InputError(
            "not a valid network file: arrays or tables are nested too deeply", source=str(path)
        ) from None
    except tomllib.TOMLDecodeError as exc:
        hint = ""
        if "overwrite" in str(exc) or "declare" in str(exc):
            hint = (
                " A waypoint, route or resource id may appear only once in its table: "
                "rename or remove the duplicate."
            )
        raise InputError(f"not a valid TOML file: {exc}.{hint}", source=str(path)) from exc
    return parse_network(data, source=str(path))


def parse_network(data: Mapping[str, Any], source: str = "<network>") -> Network:
    """Build a :class:`Network` from parsed TOML data, validating every key."""
    reject_unknown(data, _TOP_KEYS, "", source)
    for key in ("name", "aircraft", "waypoints", "routes"):
        if key not in data:
            raise InputError(f"missing required key '{key}' (see the format in the README)", source)
    name = _parse_name(data["name"], source)
    aircraft = _parse_aircraft(_table(data, "aircraft", source), source)
    raw_wps = _table(data, "waypoints", source)
    origin = _parse_origin(data.get("origin"), source)
    waypoints, origin = _parse_waypoints(raw_wps, origin, source)
    routes = _parse_routes(_table(data, "routes", source), waypoints, source)
    resources = _parse_resources(data.get("resources", {}), waypoints, routes, source)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise InputError("'description' must be a string", source)
    bad = bad_character(description, allow="\n\t")
    if bad is not None:
        raise InputError(f"'description' contains {bad}: use printable text", source)
    return Network(
        name=name,
        waypoints=waypoints,
        routes=routes,
        resources=resources,
        aircraft=aircraft,
        description=description,
        origin_latlon=origin,
    )


def network_to_dict(network: Network) -> dict[str, Any]:
    """The file representation of ``network`` (inverse of :func:`parse_network`)."""
    ac = network.aircraft
    out: dict[str, Any] = {"name": network.name}
    if network.description:
        out["description"] = network.description
    if network.origin_latlon is not None:
        out["origin"] = {"lat": network.origin_latlon[0], "lon": network.origin_latlon[1]}
    out["aircraft"] = {
        "cruise_speeds_kt": [_kt(v) for v in ac.cruise_speeds_mps],
        "min_speed_kt": _kt(ac.min_speed_mps),
        "max_speed_kt": _kt(ac.max_speed_mps),
        "speed_step_kt": _kt(ac.speed_step_mps),
        "acceleration_mps2": ac.acceleration_mps2,
    }
    out["waypoints"] = {
        w.id: ({"lat": w.lat, "lon": w.lon} if w.lat is not None else {"x_m": w.x_m, "y_m": w.y_m})
        for w in network.waypoints.values()
    }
    out["routes"] = {r.id: list(r.waypoint_ids) for r in network.routes}
    out["resources"] = {
        r.id: ({} if r.capacity is None else {"capacity": r.capacity}) for r in network.resources
    }
    return out


def save_network(network: Network, path: str | Path) -> None:
    """Write ``network`` as a TOML file that :func:`load_network` reads back unchanged."""
    Path(path).write_text(tomli_w.dumps(network_to_dict(network)), encoding="utf-8")


def _kt(mps: float) -> float:
    return round(mps / KT_TO_MPS, 9)


def _parse_name(name: Any, source: str) -> str:
    if not isinstance(name, str) or not name.strip():
        raise InputError("'name' must be a non-empty string", source)
    if len(name) > MAX_NAME_CHARS:
        raise InputError(f"'name' has {len(name)} characters; at most {MAX_NAME_CHARS}", source)
    bad = bad_character(name)
    if bad is not None:
        raise InputError(f"'name' contains {bad}: use printable text", source)
    return name


def _table(data: Mapping[str, Any], key: str, source: str) -> Mapping[str, Any]:
    value = data[key]
    if not isinstance(value, Mapping):
        raise InputError(f"'{key}' must be a table ([{key}])", source)
    return value


def _parse_aircraft(raw: Mapping[str, Any], source: str) -> AircraftPerformance:
    reject_unknown(raw, _AIRCRAFT_KEYS, "aircraft", source)
    missing = sorted(_AIRCRAFT_KEYS - set(raw))
    if missing:
        raise InputError(f"missing key 'aircraft.{missing[0]}'", source)
    speeds = raw["cruise_speeds_kt"]
    if not isinstance(speeds, list) or not speeds:
        raise InputError("'aircraft.cruise_speeds_kt' must be a non-empty list of numbers", source)

    def kt(key: str, value: Any, limits: tuple[float, float] = SPEED_RANGE_KT) -> float:
        return number_in(value, f"aircraft.{key}", source, limits, "kt") * KT_TO_MPS

    try:
        return AircraftPerformance(
            cruise_speeds_mps=tuple(kt("cruise_speeds_kt", v) for v in speeds),
            min_speed_mps=kt("min_speed_kt", raw["min_speed_kt"]),
            max_speed_mps=kt("max_speed_kt", raw["max_speed_kt"]),
            speed_step_mps=kt("speed_step_kt", raw["speed_step_kt"], SPEED_STEP_RANGE_KT),
            acceleration_mps2=number_in(
                raw["acceleration_mps2"],
                "aircraft.acceleration_mps2",
                source,
                ACCELERATION_RANGE_MPS2,
                "m/s²",
            ),
        )
    except InputError as exc:
        if exc.source is None:
            raise InputError(str(exc), source) from exc
        raise


def _parse_origin(raw: Any, source: str) -> tuple[float, float] | None:
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise InputError("'origin' must be a table {lat = ..., lon = ...}", source)
    reject_unknown(raw, _LATLON_KEYS, "origin", source)
    if set(raw) != _LATLON_KEYS:
        raise InputError("'origin' needs both 'lat' and 'lon'", source)
    return _latlon(raw, "origin", source)


def _latlon(spec: Mapping[str, Any], where: str, source: str) -> tuple[float, float]:
    return (
        number_in(spec["lat"], f"{where}.lat", source, (-90.0, 90.0), "deg"),
        number_in(spec["lon"], f"{where}.lon", source, (-180.0, 180.0), "deg"),
    )


def _parse_waypoints(
    raw: Mapping[str, Any], origin: tuple[float, float] | None, source: str
) -> tuple[dict[str, Waypoint], tuple[float, float] | None]:
    if not raw:
        raise InputError("[waypoints] is empty: define at least two waypoints", source)
    kinds: dict[str, str] = {}
    coords: dict[str, tuple[float, float]] = {}
    for wp_id, spec in raw.items():
        check_id(wp_id, "waypoint id", source)
        where = f"waypoints.{wp_id}"
        if not isinstance(spec, Mapping):
            raise InputError(
                f"'{where}' must be a table such as {{ lat = 30.0, lon = -90.0 }}", source
            )
        keys = set(spec)
        if keys == _LATLON_KEYS:
            kinds[wp_id] = "latlon"
            coords[wp_id] = _latlon(spec, where, source)
        elif keys == _XY_KEYS:
            kinds[wp_id] = "xy"
            limits = (-MAX_EXTENT_M, MAX_EXTENT_M)
            coords[wp_id] = (
                number_in(spec["x_m"], f"{where}.x_m", source, limits, "m"),
                number_in(spec["y_m"], f"{where}.y_m", source, limits, "m"),
            )
        else:
            extra = sorted(keys - _LATLON_KEYS - _XY_KEYS)
            detail = f"unknown key '{where}.{extra[0]}'" if extra else f"incomplete '{where}'"
            raise InputError(
                f"{detail}: give either 'lat' and 'lon' [deg] or 'x_m' and 'y_m' [m]", source
            )
    if len(set(kinds.values())) > 1:
        first = next(iter(kinds))
        other = next(k for k, v in kinds.items() if v != kinds[first])
        raise InputError(
            f"waypoints mix lat/lon ('{first}' or '{other}') and x_m/y_m: use one kind for all",
            source,
        )
    ids = list(coords)
    a = np.array([coords[i][0] for i in ids])
    b = np.array([coords[i][1] for i in ids])
    if kinds[ids[0]] == "xy":
        if origin is not None:
            raise InputError("'origin' applies only to lat/lon waypoints; remove it", source)
        return {i: Waypoint(i, float(a[k]), float(b[k])) for k, i in enumerate(ids)}, None
    if origin is None:
        origin = (float(a.mean()), float(b.mean()))
    xy = project_latlon(a, b, *origin)
    far = np.abs(xy).max(axis=1) > MAX_EXTENT_M
    if far.any():
        k = int(np.argmax(far))
        raise InputError(
            f"waypoint '{ids[k]}' lies {np.abs(xy[k]).max() / 1000:.0f} km from the projection "
            f"origin ({origin[0]:g}, {origin[1]:g}); a network must fit within "
            f"{MAX_EXTENT_M / 1000:.0f} km of it",
            source,
        )
    wps = {
        i: Waypoint(i, float(xy[k, 0]), float(xy[k, 1]), lat=float(a[k]), lon=float(b[k]))
        for k, i in enumerate(ids)
    }
    return wps, origin


def _parse_routes(
    raw: Mapping[str, Any], waypoints: Mapping[str, Waypoint], source: str
) -> tuple[Route, ...]:
    if not raw:
        raise InputError("[routes] is empty: define at least one route", source)
    routes = []
    for route_id, seq in raw.items():
        check_id(route_id, "route id", source)
        where = f"routes.{route_id}"
        if not isinstance(seq, list) or not all(isinstance(s, str) for s in seq):
            raise InputError(f"'{where}' must be a list of waypoint ids", source)
        if len(seq) < 2:
            raise InputError(
                f"'{where}' has {len(seq)} point(s): a route needs an origin and a destination",
                source,
            )
        for wp in seq:
            if wp not in waypoints:
                raise InputError(
                    f"'{where}' goes through unknown waypoint {shown(wp)}; "
                    "define it under [waypoints]",
                    source,
                )
        xy = np.array([[waypoints[w].x_m, waypoints[w].y_m] for w in seq])
        legs = np.hypot(*np.diff(xy, axis=0).T)
        if np.any(legs < MIN_LEG_M):
            raise InputError(_short_leg(route_id, seq, legs), source)
        routes.append(Route(route_id, tuple(seq), xy))
    return tuple(routes)


def _short_leg(route_id: str, seq: list[str], legs: np.ndarray) -> str:
    """The message for the first leg of ``route_id`` shorter than :data:`MIN_LEG_M`."""
    k = int(np.argmax(legs < MIN_LEG_M))
    a, b = seq[k], seq[k + 1]
    if a == b:
        what = f"lists waypoint '{a}' twice in a row (positions {k + 1} and {k + 2})"
        fix = f"drop one '{a}' from the route"
    else:
        what = (
            f"has a leg '{a}' -> '{b}' (positions {k + 1} and {k + 2}) only {legs[k]:.3g} m "
            "long: the two waypoints are (nearly) at the same place"
        )
        fix = "move one of them under [waypoints] or drop one from the route"
    return f"route '{route_id}' {what}; every leg must be at least {MIN_LEG_M:g} m long: {fix}"


def _parse_resources(
    raw: Any, waypoints: Mapping[str, Waypoint], routes: tuple[Route, ...], source: str
) -> tuple[Resource, ...]:
    if not isinstance(raw, Mapping):
        raise InputError("'resources' must be a table ([resources])", source)
    out = []
    for res_id, spec in raw.items():
        check_id(res_id, "resource id", source)
        where = f"resources.{res_id}"
        if not isinstance(spec, Mapping):
            raise InputError(f"'{where}' must be a table, e.g. {{}} or {{ capacity = 4 }}", source)
        reject_unknown(spec, _RESOURCE_KEYS, where, source)
        if res_id not in waypoints:
            raise InputError(
                f"resource '{res_id}' is not a waypoint; define it under [waypoints]", source
            )
        if not any(res_id in r.waypoint_ids for r in routes):
            raise InputError(f"resource '{res_id}' is not on any route", source)
        cap = spec.get("capacity")
        if cap is not None and (
            isinstance(cap, bool) or not isinstance(cap, int) or not 1 <= cap <= MAX_CAPACITY
        ):
            raise InputError(
                f"'{where}.capacity' must be an integer from 1 to {MAX_CAPACITY} "
                f"(got {shown(cap)})",
                source,
            )
        out.append(Resource(res_id, cap))
    return tuple(out)

"""Inputs of ``deconflict scenario build``: vertiport and route lists (CSV), and the ranges of
the builder's settings.

Light on purpose (csv, no numpy): the CLI checks its options against these ranges, and a
broken file is refused, before anything heavy loads.

Vertiport CSV (one point per row; ``site`` is optional free text)::

    name,lat,lon,site
    DFW,32.8998,-97.0403,DFW International Airport

Route CSV (``via`` optional: names of points of the vertiport list, separated by ``;``)::

    origin,destination,via
    DFW,DAL,
    DAL,RUN,LCO;ADS
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

from deconflict.airspace.textfile import check_id, decimal, read_text, shown
from deconflict.checks import Range
from deconflict.errors import InputError
from deconflict.units import EARTH_RADIUS_M

SEPARATION_M = Range(0, 50_000, unit="m")
"""Lateral separation the builder requires between nearly parallel corridors [m]."""
PARALLEL_DEG = Range(0, 45, lo_open=True, unit="deg")
"""Angle under which two corridors count as nearly parallel [deg]."""
TOLERANCE_M = Range(1, 5_000, unit="m")
"""Points closer than this are one waypoint [m] (at least the network's 1 m shortest leg)."""
OFFSET_M = Range(0, 20_000, unit="m")
"""Lateral offset to the right of a one-way corridor without via points [m]."""
WITHIN_KM = Range(0, 1_000, lo_open=True, unit="km")
"""Distance under which the ``--within-km`` rule links two vertiports [km]."""
CAPACITY = Range(1, 10_000)
"""Default capacity of every resource found [flights per DCB window]."""


@dataclass(frozen=True)
class Vertiport:
    """A named point of a vertiport list (a vertiport, or a fix that routes go via)."""

    name: str
    """Unique name; becomes the waypoint id."""
    lat: float
    """Latitude [deg]."""
    lon: float
    """Longitude [deg]."""
    site: str = ""
    """What is there, free text (for people; not used by the model)."""


@dataclass(frozen=True)
class RouteSpec:
    """One requested route: origin to destination through optional via points."""

    origin: str
    """Origin point name."""
    destination: str
    """Destination point name."""
    via: tuple[str, ...] = ()
    """Intermediate point names, in flying order."""

    @property
    def id(self) -> str:
        """Route id: ``ORIGIN-DESTINATION``."""
        return f"{self.origin}-{self.destination}"


def _header(
    line: tuple[int, list[str]], required: tuple[str, ...], optional: tuple[str, ...], src: str
) -> list[str]:
    lineno, cells = line
    header = [c.strip() for c in cells]
    allowed = f"the header must name {', '.join(required)} (optional: {', '.join(optional)})"
    for i, name in enumerate(header):
        if name not in required + optional:
            raise InputError(f"line {lineno}: unknown column {shown(name)}; {allowed}", src)
        if header.index(name) != i:
            raise InputError(f"line {lineno}: column '{name}' appears twice; keep one", src)
    for name in required:
        if name not in header:
            raise InputError(f"line {lineno}: missing column '{name}'; {allowed}", src)
    return header


def _records(
    path: Path, what: str, required: tuple[str, ...], optional: tuple[str, ...]
) -> list[tuple[int, dict[str, str]]]:
    src = str(path)
    text = read_text(path, what)
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    try:
        rows = [(reader.line_num, r) for r in reader if any(c.strip() for c in r)]
    except csv.Error as exc:
        raise InputError(f"line {reader.line_num}: not valid CSV ({exc})", src) from None
    if len(rows) < 2:
        raise InputError(f"the {what} needs a header line and at least one row", src)
    header = _header(rows[0], required, optional, src)
    out = []
    for lineno, row in rows[1:]:
        if len(row) != len(header):
            raise InputError(
                f"line {lineno}: {len(row)} fields but the header has {len(header)}", src
            )
        out.append((lineno, {h: c.strip() for h, c in zip(header, row, strict=True)}))
    return out


def load_vertiports(path: str | Path) -> tuple[Vertiport, ...]:
    """Read a vertiport CSV (``name,lat,lon[,site]``).

    Raises:
        InputError: naming the file, line and column: a missing column, a bad or duplicate
            name, a latitude outside [-90, 90] or longitude outside [-180, 180] degrees.
    """
    path = Path(path)
    src = str(path)
    seen: dict[str, int] = {}
    out = []
    for lineno, cells in _records(path, "vertiport file", ("name", "lat", "lon"), ("site",)):
        name = check_id(cells["name"], f"line {lineno}: name", src)
        if name in seen:
            raise InputError(
                f"line {lineno}: duplicate name '{name}' (first on line {seen[name]}); "
                "every vertiport needs its own name",
                src,
            )
        seen[name] = lineno
        lat = decimal(cells["lat"], "lat", f"line {lineno}: ", src, "degrees")
        lon = decimal(cells["lon"], "lon", f"line {lineno}: ", src, "degrees")
        for field, value, bound in (("lat", lat, 90.0), ("lon", lon, 180.0)):
            if not -bound <= value <= bound:
                raise InputError(
                    f"line {lineno}: {field} {cells[field]} of '{name}' is outside "
                    f"[-{bound:g}, {bound:g}] degrees",
                    src,
                )
        out.append(Vertiport(name, lat, lon, cells.get("site", "")))
    return tuple(out)


def load_routes(path: str | Path, points: tuple[Vertiport, ...]) -> tuple[RouteSpec, ...]:
    """Read a route CSV (``origin,destination[,via]``) against the points of ``points``.

    Raises:
        InputError: naming the file, line and column: an unknown point, a route from a point
            to itself, or the same origin and destination twice.
    """
    path = Path(path)
    src = str(path)
    names = {p.name for p in points}
    seen: dict[str, int] = {}
    out = []
    for lineno, cells in _records(path, "route file", ("origin", "destination"), ("via",)):
        via_text = cells.get("via", "")
        via = tuple(v.strip() for v in via_text.split(";")) if via_text else ()
        for field, value in [("origin", cells["origin"]), ("destination", cells["destination"])] + [
            ("via", v) for v in via
        ]:
            if value not in names:
                raise InputError(
                    f"line {lineno}: {field} {shown(value)} is not in the vertiport list; "
                    "add it there or correct the name",
                    src,
                )
        spec = RouteSpec(cells["origin"], cells["destination"], via)
        if spec.origin == spec.destination:
            raise InputError(f"line {lineno}: origin and destination are both '{spec.origin}'", src)
        if spec.id in seen:
            raise InputError(
                f"line {lineno}: route {spec.origin} -> {spec.destination} is listed twice "
                f"(first on line {seen[spec.id]}); keep one",
                src,
            )
        seen[spec.id] = lineno
        out.append(spec)
    return tuple(out)


def distance_km(a: Vertiport, b: Vertiport) -> float:
    """Great-circle distance between two points [km] (haversine, spherical Earth)."""
    k = math.pi / 180.0
    h = (
        math.sin((b.lat - a.lat) * k / 2) ** 2
        + math.cos(a.lat * k) * math.cos(b.lat * k) * math.sin((b.lon - a.lon) * k / 2) ** 2
    )
    return 2 * EARTH_RADIUS_M / 1000.0 * math.asin(math.sqrt(h))


def routes_within(points: tuple[Vertiport, ...], within_km: float) -> tuple[RouteSpec, ...]:
    """Both directions between every pair of points closer than ``within_km`` [km], nearest
    pair first (ties in list order)."""
    pairs = sorted(
        (distance_km(a, b), i, j)
        for i, a in enumerate(points)
        for j, b in enumerate(points)
        if i < j and distance_km(a, b) <= within_km
    )
    if not pairs:
        raise InputError(
            f"--within-km {within_km:g}: no two vertiports are that close; give a larger distance"
        )
    out = []
    for _, i, j in pairs:
        a, b = points[i].name, points[j].name
        out += [RouteSpec(a, b), RouteSpec(b, a)]
    return tuple(out)


def routes_hub(points: tuple[Vertiport, ...], hub: str) -> tuple[RouteSpec, ...]:
    """Hub and spoke: both directions between ``hub`` and every other point."""
    if hub not in {p.name for p in points}:
        raise InputError(f"--hub {shown(hub)} is not in the vertiport list")
    out = []
    for p in points:
        if p.name != hub:
            out += [RouteSpec(hub, p.name), RouteSpec(p.name, hub)]
    return tuple(out)

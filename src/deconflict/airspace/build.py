"""Networks that build themselves: vertiports + routes -> crossings, merges, resources, TOML.

Everything happens in the network's local metric frame (:func:`project_latlon` around the
mean of the vertiports). The steps, in order:

1. **Corridors.** A route is origin -> via points -> destination. A route without via points
   may be offset to the right by ``offset_m`` (one-way corridors, so that A->B and B->A fly
   ``2 offset_m`` apart): it leaves the origin towards a point ``2 offset_m`` along and
   ``offset_m`` to the right (27 deg off the straight line), flies parallel to the straight
   line and comes back to the destination the same way; it needs a route at least
   ``5 offset_m`` long.
2. **Crossings.** Every pair of legs of two routes is intersected exactly (segment-segment, in
   metres). A point within ``tolerance_m`` of an existing waypoint *is* that waypoint; others
   become new waypoints ``X001``, ``X002`` ... in route order. Each is inserted on every leg
   it lies on, splitting the leg.
3. **Resources.** A waypoint inside some route (not only its origin or destination) that
   routes reach from two or more different waypoints is a merge or a crossing: it becomes a
   resource (capacity ``capacity``, or the planner's default). A diverge (same predecessor)
   needs none; arrivals at and departures from a vertiport are the vertiport's business, not
   a corridor resource (a vertiport that a route flies over is a corridor point like any).
4. **Lateral separation.** Two legs of different routes that are nearly parallel (within
   ``parallel_deg``) and come closer than ``separation_m`` without meeting at a waypoint are
   refused, listing the pairs: nothing on such corridors would keep their aircraft apart.
   The same leg flown both ways is such a pair, and so is a leg leaving a waypoint back along
   another route's leg arriving there (a head-on corridor).

The result goes through :func:`~deconflict.airspace.files.parse_network`, so a built network
passes every check that a hand-written file does;
:func:`~deconflict.airspace.network_toml.network_toml` writes it as a file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from deconflict.airspace.files import MIN_LEG_M, parse_network
from deconflict.airspace.network import Network, project_latlon
from deconflict.airspace.vertiports import RouteSpec, Vertiport
from deconflict.errors import InputError
from deconflict.units import EARTH_RADIUS_M

DEFAULT_AIRCRAFT: dict[str, Any] = {
    "cruise_speeds_kt": [64, 66, 68, 70],
    "min_speed_kt": 10,
    "max_speed_kt": 70,
    "speed_step_kt": 5,
    "acceleration_mps2": 3.5,
}
"""Aircraft block of a built network: the EC135-like rotorcraft of ``icm-paper-v1``."""

LATLON_DECIMALS = 7
"""Decimals of the lat/lon written for a computed waypoint (1e-7 deg is about 1 cm)."""


@dataclass(frozen=True)
class BuildOptions:
    """Settings of :func:`build_network`."""

    separation_m: float = 500.0
    """Lateral separation between nearly parallel corridors [m]; 500 m is the well-clear
    distance that ``plan --method conflict-free`` keeps by default."""
    parallel_deg: float = 10.0
    """Corridors whose directions differ by less than this are nearly parallel [deg]."""
    tolerance_m: float = 50.0
    """Points closer than this are one waypoint [m]."""
    offset_m: float = 0.0
    """Right-hand offset of a corridor without via points [m]; 0 = the straight line."""
    capacity: int | None = None
    """Capacity of every resource found; ``None`` = the planner's default."""


@dataclass(frozen=True)
class BuildResult:
    """A built network and what the builder found."""

    network: Network
    """The network (local frame around ``data['origin']``)."""
    data: dict[str, Any]
    """Its file representation, as written to TOML."""
    crossings: tuple[str, ...]
    """Waypoints made at corridor crossings."""
    merges: tuple[str, ...]
    """The other resources: shared via points where routes join, or a vertiport or corridor
    point that a crossing snapped to."""


class _Points:
    """Named points in the local frame, with snapping of new points to existing ones."""

    def __init__(self, tolerance_m: float) -> None:
        self.tol = tolerance_m
        self.names: list[str] = []
        self.xy: list[tuple[float, float]] = []
        self.index: dict[str, int] = {}

    def add(self, name: str, x: float, y: float) -> str:
        self.index[name] = len(self.names)
        self.names.append(name)
        self.xy.append((x, y))
        return name

    def near(self, x: float, y: float) -> str | None:
        """The first point within tolerance of (x, y), if any."""
        if not self.xy:
            return None
        d = np.hypot(*(np.asarray(self.xy) - (x, y)).T)
        k = int(np.argmin(d))
        return self.names[k] if d[k] < self.tol else None

    def at(self, name: str) -> np.ndarray:
        return np.asarray(self.xy[self.index[name]])


def build_network(
    name: str,
    vertiports: tuple[Vertiport, ...],
    routes: tuple[RouteSpec, ...],
    options: BuildOptions = BuildOptions(),  # noqa: B008 - frozen, so sharing it is safe
    description: str = "",
    source: str | None = None,
) -> BuildResult:
    """Build a network from vertiports and routes (see the module docstring for the steps).

    Raises:
        InputError: two vertiports at one place (naming ``source``, the vertiport file), a
            route too short for its offset, or nearly parallel corridors closer than
            ``options.separation_m``.
    """
    if not routes:
        raise InputError("no routes to build: give a route list or a rule")
    lat0 = round(float(np.mean([v.lat for v in vertiports])), 6)
    lon0 = round(float(np.mean([v.lon for v in vertiports])), 6)
    xy = project_latlon(
        np.array([v.lat for v in vertiports]), np.array([v.lon for v in vertiports]), lat0, lon0
    )
    points = _Points(options.tolerance_m)
    for v, (x, y) in zip(vertiports, xy, strict=True):
        twin = points.near(float(x), float(y))
        if twin is not None:
            raise InputError(
                f"vertiports '{twin}' and '{v.name}' are less than {options.tolerance_m:g} m "
                "apart: they are one place; drop one or move it",
                source,
            )
        points.add(v.name, float(x), float(y))
    paths = {r.id: _corridor(r, points, options.offset_m) for r in routes}
    crossings = _insert_crossings(paths, points)
    _check_lateral(paths, points, options)
    resources = _resources(paths)
    data = _file_data(name, description, (lat0, lon0), paths, points, resources, options)
    network = parse_network(data, source=f"network '{name}'")
    made = set(crossings)
    return BuildResult(
        network,
        data,
        tuple(r for r in resources if r in made),
        tuple(r for r in resources if r not in made),
    )


def keep_clear(
    vertiports: tuple[Vertiport, ...],
    routes: tuple[RouteSpec, ...],
    options: BuildOptions = BuildOptions(),  # noqa: B008 - frozen, so sharing it is safe
) -> tuple[tuple[RouteSpec, ...], tuple[RouteSpec, ...]]:
    """(kept, left out): the routes taken in order, both directions of a vertiport pair
    together, each pair kept unless it makes the network fail the lateral-separation check.

    Greedy, so the order matters: :func:`~deconflict.airspace.vertiports.routes_within` gives
    the nearest pairs first.
    """
    groups: dict[frozenset[str], list[RouteSpec]] = {}
    for r in routes:
        groups.setdefault(frozenset((r.origin, r.destination)), []).append(r)
    kept: list[RouteSpec] = []
    dropped: list[RouteSpec] = []
    for group in groups.values():
        try:
            build_network("trial", vertiports, (*kept, *group), options)
        except InputError as exc:
            if "nearly parallel corridors" not in str(exc):
                raise
            dropped += group
        else:
            kept += group
    return tuple(kept), tuple(dropped)


def _corridor(route: RouteSpec, points: _Points, offset_m: float) -> list[str]:
    """The waypoint names of ``route`` before crossings are inserted (offset points added)."""
    if route.via or offset_m == 0:
        return [route.origin, *route.via, route.destination]
    a, b = points.at(route.origin), points.at(route.destination)
    length = float(np.hypot(*(b - a)))
    if length < 5 * offset_m:
        raise InputError(
            f"route {route.origin} -> {route.destination} is {length:.0f} m long, too short for "
            f"a corridor offset of {offset_m:g} m (it needs 5 x the offset): give it via points "
            "in a route list, or a smaller --offset"
        )
    along = (b - a) / length
    right = np.array([along[1], -along[0]])
    # exit and entry legs 27 deg off the line (atan 1/2): gentle, yet short enough that
    # departures from one vertiport spread apart quickly
    p1 = a + offset_m * (2 * along + right)
    p2 = b + offset_m * (right - 2 * along)
    names = [f"{route.id}.1", f"{route.id}.2"]
    for nm, p in zip(names, (p1, p2), strict=True):
        points.add(nm, float(p[0]), float(p[1]))
    return [route.origin, *names, route.destination]


def _intersection(
    p: np.ndarray, p2: np.ndarray, q: np.ndarray, q2: np.ndarray
) -> np.ndarray | None:
    """The point where segments p-p2 and q-q2 meet, or ``None`` (parallel ones: ``None``)."""
    r, s = p2 - p, q2 - q
    denom = r[0] * s[1] - r[1] * s[0]
    if abs(denom) <= 1e-12 * float(np.hypot(*r) * np.hypot(*s)):
        return None
    d = q - p
    t = (d[0] * s[1] - d[1] * s[0]) / denom
    u = (d[0] * r[1] - d[1] * r[0]) / denom
    if not (0.0 <= t <= 1.0 and 0.0 <= u <= 1.0):
        return None
    return p + t * r


def _insert_crossings(paths: dict[str, list[str]], points: _Points) -> list[str]:
    """Insert every corridor crossing into ``paths`` (in place); return the new points."""
    ids = list(paths)
    on_leg: dict[tuple[str, int], set[str]] = {}
    created: list[str] = []
    for i, ra in enumerate(ids):
        for ka in range(len(paths[ra]) - 1):
            a1, a2 = points.at(paths[ra][ka]), points.at(paths[ra][ka + 1])
            for rb in ids[i + 1 :]:
                for kb in range(len(paths[rb]) - 1):
                    hit = _intersection(
                        a1, a2, points.at(paths[rb][kb]), points.at(paths[rb][kb + 1])
                    )
                    if hit is None:
                        continue
                    name = points.near(float(hit[0]), float(hit[1]))
                    if name is None:
                        name = points.add(f"X{len(created) + 1:03d}", float(hit[0]), float(hit[1]))
                        created.append(name)
                    on_leg.setdefault((ra, ka), set()).add(name)
                    on_leg.setdefault((rb, kb), set()).add(name)
    for rid in ids:
        old = paths[rid]
        new = [old[0]]
        for k in range(len(old) - 1):
            start = points.at(old[k])
            extra = on_leg.get((rid, k), set()) - {old[k], old[k + 1]}
            new += sorted(extra, key=lambda n: (float(np.hypot(*(points.at(n) - start))), n))
            new.append(old[k + 1])
        paths[rid] = new
    return created


def _segment_distance(p: np.ndarray, p2: np.ndarray, q: np.ndarray, q2: np.ndarray) -> float:
    """Smallest distance between segments p-p2 and q-q2 [m]."""
    if _intersection(p, p2, q, q2) is not None:
        return 0.0

    def to_segment(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        ab = b - a
        t = float(np.clip(np.dot(x - a, ab) / np.dot(ab, ab), 0.0, 1.0))
        return float(np.hypot(*(x - (a + t * ab))))

    return min(
        to_segment(p, q, q2), to_segment(p2, q, q2), to_segment(q, p, p2), to_segment(q2, p, p2)
    )


def _far_end_gap(p: np.ndarray, p2: np.ndarray, q: np.ndarray, q2: np.ndarray) -> float:
    """Lateral gap of two anti-parallel legs meeting at one end: the distance of the shorter
    leg's far end from the other leg [m]."""
    short, other = (
        ((p, p2), (q, q2)) if np.hypot(*(p2 - p)) <= np.hypot(*(q2 - q)) else ((q, q2), (p, p2))
    )
    far = short[0] if any(np.array_equal(short[1], o) for o in other) else short[1]
    ab = other[1] - other[0]
    t = float(np.clip(np.dot(far - other[0], ab) / np.dot(ab, ab), 0.0, 1.0))
    return float(np.hypot(*(far - (other[0] + t * ab))))


def _check_lateral(paths: dict[str, list[str]], points: _Points, options: BuildOptions) -> None:
    """Refuse nearly parallel legs of different routes closer than the separation."""
    legs = [
        (rid, path[k], path[k + 1]) for rid, path in paths.items() for k in range(len(path) - 1)
    ]
    start = np.array([points.at(a) for _, a, _ in legs])  # (n_legs, 2) [m]
    end = np.array([points.at(b) for _, _, b in legs])  # (n_legs, 2) [m]
    unit = (end - start) / np.hypot(*(end - start).T)[:, None]
    cos = np.abs(unit @ unit.T)
    # bounding boxes grown by the separation: only overlapping ones can be that close
    lo, hi = np.minimum(start, end), np.maximum(start, end)
    overlap = np.all(
        (lo[:, None, :] - options.separation_m <= hi[None, :, :])
        & (lo[None, :, :] <= hi[:, None, :] + options.separation_m),
        axis=-1,
    )
    cand = np.triu(overlap & (cos >= math.cos(math.radians(options.parallel_deg))), k=1)
    close: list[str] = []
    for i, j in zip(*np.nonzero(cand), strict=True):
        (ra, a1, a2), (rb, b1, b2) = legs[i], legs[j]
        if ra == rb or (a1, a2) == (b1, b2):
            continue  # a shared corridor flown the same way is a merge, not a conflict
        gap = _segment_distance(start[i], end[i], start[j], end[j])
        if len({a1, a2} & {b1, b2}) == 1:
            # legs meeting at a waypoint: a merge or a diverge is fine, but one leg arriving
            # where the other leaves, back along it, is a head-on corridor
            chained = a2 == b1 or b2 == a1
            if not chained or float(unit[i] @ unit[j]) > 0:
                continue
            gap = _far_end_gap(start[i], end[i], start[j], end[j])
        if gap < options.separation_m:
            angle = math.degrees(math.acos(min(float(cos[i, j]), 1.0)))
            close.append(
                f"{ra} leg {a1}->{a2} and {rb} leg {b1}->{b2} ({gap:.0f} m apart, {angle:.1f} deg)"
            )
    if close:
        listed = "; ".join(close[:8]) + (f"; and {len(close) - 8} more" if len(close) > 8 else "")
        raise InputError(
            f"{len(close)} pair(s) of nearly parallel corridors (within "
            f"{options.parallel_deg:g} deg) come closer than the lateral separation "
            f"{options.separation_m:g} m with no waypoint between them: {listed}. "
            "Separate them with via points or --offset (one-way corridors), join them at a "
            "shared via point, or lower --separation"
        )


def _resources(paths: dict[str, list[str]]) -> list[str]:
    """Merges and crossings, in route order: waypoints inside some route that routes reach
    from two or more different waypoints."""
    preds: dict[str, set[str]] = {}
    interior: set[str] = set()
    order: list[str] = []
    for path in paths.values():
        interior.update(path[1:-1])
        for k in range(1, len(path)):
            if path[k] not in preds:
                order.append(path[k])
            preds.setdefault(path[k], set()).add(path[k - 1])
    return [w for w in order if w in interior and len(preds[w]) >= 2]


def _latlon(xy: np.ndarray, lat0: float, lon0: float) -> tuple[float, float]:
    """Inverse of :func:`project_latlon` [deg], rounded to :data:`LATLON_DECIMALS`."""
    k = 180.0 / math.pi
    lat = lat0 + float(xy[1]) / EARTH_RADIUS_M * k
    lon = lon0 + float(xy[0]) / (EARTH_RADIUS_M * math.cos(lat0 / k)) * k
    return round(lat, LATLON_DECIMALS), round(lon, LATLON_DECIMALS)


def _file_data(
    name: str,
    description: str,
    origin: tuple[float, float],
    paths: dict[str, list[str]],
    points: _Points,
    resources: list[str],
    options: BuildOptions,
) -> dict[str, Any]:
    used = list(dict.fromkeys(w for path in paths.values() for w in path))
    waypoints = {}
    for w in used:
        lat, lon = _latlon(points.at(w), *origin)
        waypoints[w] = {"lat": lat, "lon": lon}
    data: dict[str, Any] = {"name": name}
    if description:
        data["description"] = description
    data["origin"] = {"lat": origin[0], "lon": origin[1]}
    data["aircraft"] = dict(DEFAULT_AIRCRAFT)
    data["waypoints"] = waypoints
    data["routes"] = {rid: path for rid, path in paths.items()}
    cap = {} if options.capacity is None else {"capacity": options.capacity}
    data["resources"] = {r: dict(cap) for r in resources}
    for rid, path in paths.items():
        xy = np.array([points.at(w) for w in path])
        if np.hypot(*np.diff(xy, axis=0).T).min() < MIN_LEG_M:
            raise InputError(
                f"route {rid}: two of its waypoints are less than {MIN_LEG_M:g} m apart"
            )
    return data

"""BlueSky scenario (``.scn``) text: the commands that fly one episode, written and read back.

A ``.scn`` file is one command per line, ``HH:MM:SS.hh>COMMAND args``; BlueSky stacks each
line when its simulated time reaches the stamp. What an episode needs, in the order BlueSky
needs it (:func:`episode_lines`):

1. set-up at 00:00:00.00: ``CASMACHTHR 0`` (otherwise a speed below the CAS/Mach threshold,
   about 2 m/s, is read as a Mach number), conflict detection ``ASAS ON|OFF`` and ``RESO OFF``
   (BlueSky must watch, not steer), and the time step ``DT`` when one is asked for;
2. per flight, at its release time: ``CRE`` at the origin with the heading of the first leg,
   the cruise altitude and the cruise speed as CAS (BlueSky's speeds are calibrated, ours
   true: :func:`~deconflict.bluesky.geo.tas_to_cas_mps`), then one ``ADDWPT`` per route vertex
   as lat/lon (named fixes would need a ``DEFWPT`` each, many times slower to add), then
   ``AT <last waypoint> DO DEL``: deletion on arrival. ``CRE`` must come first: a command for
   an aircraft that does not exist yet fails. No waypoint carries a speed: VNAV would then set
   speeds at waypoints, and a later ``SPD`` switches VNAV speed off for good;
3. with a recorded tactical run, every speed advisory as ``SPD <acid> <CAS kt>`` at its
   decision time.

:func:`parse_scn` reads such a file back strictly (BlueSky itself skips a malformed line
silently, and skips lines shorter than ten characters), and :func:`read_flights` recovers
each flight's creation time, waypoints and speeds, so an export can be checked round trip.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from deconflict.airspace.network import Network
from deconflict.bluesky.geo import GeoFrame, tas_to_cas_mps
from deconflict.errors import InputError
from deconflict.sim.state import Episode
from deconflict.units import FT_TO_M, KT_TO_MPS

AIRCRAFT_TYPE = "EC35"
"""BlueSky (OpenAP) type of every flight: the EC135 rotorcraft, whose 3.5 m/s² acceleration
limit is the scenario's."""
TIME_RESOLUTION_S = 0.01
"""A ``.scn`` time stamp's resolution (hundredths of a second) [s]."""


@dataclass(frozen=True)
class ScnLine:
    """One time-stamped command."""

    time_s: float
    """Simulated time at which BlueSky stacks the command [s]."""
    command: str
    """The command text, without the time stamp."""


@dataclass(frozen=True)
class ScnSettings:
    """How an episode is set up in BlueSky."""

    altitude_ft: float = 400.0
    """Cruise altitude of every flight [ft] (co-altitude traffic)."""
    conflict_detection: bool = False
    """BlueSky's own conflict detection on (``ASAS ON``); resolution stays off."""
    dt_s: float | None = None
    """BlueSky's time step [s]; None keeps BlueSky's default (0.05 s)."""
    aircraft_type: str = AIRCRAFT_TYPE
    """BlueSky aircraft type of every flight."""

    @property
    def altitude_m(self) -> float:
        """Cruise altitude [m]."""
        return self.altitude_ft * FT_TO_M


def acid(slot: int) -> str:
    """BlueSky call sign of the flight in slot ``slot`` of an episode: ``F0001``, ``F0002``, …"""
    return f"F{slot + 1:04d}"


def slot_of(callsign: str) -> int:
    """Inverse of :func:`acid`."""
    return int(callsign[1:]) - 1


def format_time(t_s: float) -> str:
    """``HH:MM:SS.hh`` of ``t_s`` [s], rounded up to the next hundredth (never early)."""
    hundredths = math.ceil(round(t_s / TIME_RESOLUTION_S, 6))
    h, rest = divmod(hundredths, 360_000)
    m, rest = divmod(rest, 6000)
    return f"{h:02d}:{m:02d}:{rest // 100:02d}.{rest % 100:02d}"


def format_scn(lines: Iterable[ScnLine], header: Sequence[str] = ()) -> str:
    """The text of a ``.scn`` file: ``header`` lines as comments, then the commands in time
    order (stable: the order of equal times is kept, as BlueSky needs it)."""
    out = [f"# {h}" for h in header]
    for line in sorted(lines, key=lambda ln: round(ln.time_s / TIME_RESOLUTION_S, 6)):
        out.append(f"{format_time(line.time_s)}>{line.command}")
    return "\n".join(out) + "\n"


def parse_scn(text: str, source: str = "scenario") -> list[ScnLine]:
    """The commands of ``.scn`` text; comments and blank lines skipped, anything else that is
    not ``HH:MM:SS.hh>COMMAND`` an :class:`InputError` naming the line."""
    out = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        stamp, sep, command = line.partition(">")
        parts = stamp.strip().split(":")
        try:
            if not sep or len(parts) != 3 or not command.strip():
                raise ValueError
            t = int(parts[0]) * 3600.0 + int(parts[1]) * 60.0 + float(parts[2])
        except ValueError:
            raise InputError(
                f"line {number}: '{raw.strip()}' is not HH:MM:SS.hh>COMMAND", source=source
            ) from None
        out.append(ScnLine(t, command.strip()))
    return out


def setup_lines(settings: ScnSettings) -> list[ScnLine]:
    """The commands that make BlueSky behave like this setting, at time 0."""
    lines = [ScnLine(0.0, "CASMACHTHR 0")]
    if settings.dt_s is not None:
        lines.append(ScnLine(0.0, f"DT {settings.dt_s:g}"))
    lines.append(ScnLine(0.0, "ASAS ON" if settings.conflict_detection else "ASAS OFF"))
    lines.append(ScnLine(0.0, "RESO OFF"))
    return lines


def flight_lines(
    callsign: str,
    vertices_m: np.ndarray,
    cas_kt: float,
    t_s: float,
    frame: GeoFrame,
    settings: ScnSettings,
    start_m: float = 0.0,
) -> list[ScnLine]:
    """Create one flight at ``t_s``, ``start_m`` along its first leg, with its route and its
    deletion on arrival.

    Args:
        callsign: BlueSky id.
        vertices_m: the route's vertices, origin first, (k, 2) [m].
        cas_kt: cruise speed as CAS [kt].
        t_s: creation time [s].
        frame: the network's geographic frame.
        settings: altitude and aircraft type.
        start_m: distance from the origin along the first leg [m] (the driver creates a flight
            at the first step after its release, where it would be by then).
    """
    first = vertices_m[1] - vertices_m[0]
    start = vertices_m[0] + first / np.hypot(*first) * start_m
    lat, lon = frame.to_latlon(np.vstack([start, vertices_m[1:]]))
    heading = math.degrees(math.atan2(first[0], first[1])) % 360.0
    lines = [
        ScnLine(
            t_s,
            f"CRE {callsign} {settings.aircraft_type} {lat[0]:.8f} {lon[0]:.8f} {heading:.4f} "
            f"{settings.altitude_ft:g} {cas_kt:.4f}",
        )
    ]
    lines += [
        ScnLine(t_s, f"ADDWPT {callsign} {a:.8f} {b:.8f}")
        for a, b in zip(lat[1:], lon[1:], strict=True)
    ]
    # ADDWPT names a lat/lon waypoint after the aircraft: F0001001, F0001002, ...
    last = f"{callsign}{len(vertices_m) - 1:03d}"
    lines.append(ScnLine(t_s, f"{callsign} AT {last} DO DEL {callsign}"))
    return lines


def speed_line(t_s: float, callsign: str, tas_mps: float, settings: ScnSettings) -> ScnLine:
    """A speed advisory: ``SPD`` with the commanded true airspeed as CAS [kt]."""
    cas = float(tas_to_cas_mps(tas_mps, settings.altitude_m)) / KT_TO_MPS
    return ScnLine(t_s, f"SPD {callsign} {cas:.4f}")


@dataclass(frozen=True)
class Advisory:
    """One recorded speed advisory of a tactical run."""

    t_s: float
    """Decision time [s]."""
    slot: int
    """Flight's slot in the episode."""
    target_mps: float
    """Commanded true airspeed [m/s]."""


def episode_lines(
    episode: Episode,
    network: Network,
    frame: GeoFrame,
    settings: ScnSettings,
    advisories: Sequence[Advisory] = (),
) -> list[ScnLine]:
    """Every command of one episode: set-up, flights at their release times, advisories."""
    speeds = episode.schedule.cruise_speed_mps
    if speeds is None:
        raise ValueError("the episode's schedule must carry cruise speeds")
    cas_kt = tas_to_cas_mps(speeds, settings.altitude_m) / KT_TO_MPS
    lines = setup_lines(settings)
    for slot, (r, t) in enumerate(zip(episode.schedule.route, episode.release_s, strict=True)):
        vertices = network.routes[int(r)].xy_m
        lines += flight_lines(acid(slot), vertices, float(cas_kt[slot]), float(t), frame, settings)
    lines += [speed_line(a.t_s, acid(a.slot), a.target_mps, settings) for a in advisories]
    return lines


@dataclass
class ScnFlight:
    """One flight as a ``.scn`` file describes it."""

    callsign: str
    created_s: float
    """Time of its ``CRE`` [s]."""
    latlon: list[tuple[float, float]] = field(default_factory=list)
    """Creation point, then every ``ADDWPT`` [deg]."""
    cas_kt: list[tuple[float, float]] = field(default_factory=list)
    """(time [s], CAS [kt]) of the creation speed and every ``SPD``."""
    deleted_at: str | None = None
    """Waypoint at which it is deleted (``AT … DO DEL``)."""


def read_flights(lines: Iterable[ScnLine]) -> dict[str, ScnFlight]:
    """The flights of parsed ``.scn`` lines, by call sign (commands other than CRE, ADDWPT,
    SPD and AT … DO DEL are set-up and are not part of a flight)."""
    flights: dict[str, ScnFlight] = {}
    for line in lines:
        words = line.command.split()
        head = words[0].upper()
        if head == "CRE":
            f = ScnFlight(words[1], line.time_s)
            f.latlon.append((float(words[3]), float(words[4])))
            f.cas_kt.append((line.time_s, float(words[7])))
            flights[words[1]] = f
        elif head == "ADDWPT":
            flights[words[1]].latlon.append((float(words[2]), float(words[3])))
        elif head == "SPD":
            flights[words[1]].cas_kt.append((line.time_s, float(words[2])))
        elif len(words) >= 6 and words[1].upper() == "AT" and words[3:5] == ["DO", "DEL"]:
            flights[words[0]].deleted_at = words[2]
    return flights

"""Demand CSV files: ``flight_id,route,scheduled_departure_s[,cruise_speed_kt]``."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from deconflict.airspace.network import Network
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError
from deconflict.units import KT_TO_MPS

REQUIRED_COLUMNS = ("flight_id", "route", "scheduled_departure_s")
OPTIONAL_COLUMNS = ("cruise_speed_kt",)


def load_schedule(path: str | Path, network: Network) -> Schedule:
    """Read and validate a demand CSV against ``network``.

    Raises:
        InputError: naming the file, the line and the fix for: a missing or
            unknown column, an unknown route, a negative or non-numeric time or
            speed, a duplicate flight id, or a file without flights.
    """
    path = Path(path)
    src = str(path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise InputError(f"cannot read demand file: {exc.strerror}", source=src) from exc
    rows = [r for r in rows if any(cell.strip() for cell in r)]
    if not rows:
        raise InputError(
            "the demand file is empty: it needs a header "
            f"'{','.join(REQUIRED_COLUMNS)}' and at least one flight",
            source=src,
        )
    header = [h.strip() for h in rows[0]]
    for name in REQUIRED_COLUMNS:
        if name not in header:
            raise InputError(
                f"line 1: missing column '{name}'; the header must contain "
                f"{', '.join(REQUIRED_COLUMNS)} (optional: {', '.join(OPTIONAL_COLUMNS)})",
                source=src,
            )
    unknown = [h for h in header if h not in REQUIRED_COLUMNS + OPTIONAL_COLUMNS]
    if unknown:
        raise InputError(f"line 1: unknown column '{unknown[0]}'", source=src)
    if len(rows) == 1:
        raise InputError("the demand file has a header but no flights", source=src)
    col = {h: i for i, h in enumerate(header)}
    has_speed = "cruise_speed_kt" in col
    ids: list[str] = []
    routes: list[int] = []
    times: list[float] = []
    speeds: list[float] = []
    seen: dict[str, int] = {}
    for lineno, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(
                f"line {lineno}: {len(row)} fields but the header has {len(header)}", source=src
            )
        cells = {h: row[i].strip() for h, i in col.items()}
        fid = cells["flight_id"]
        if not fid:
            raise InputError(f"line {lineno}: empty flight_id", source=src)
        if fid in seen:
            raise InputError(
                f"line {lineno}: duplicate flight_id '{fid}' (first on line {seen[fid]}); "
                "every flight needs its own id",
                source=src,
            )
        seen[fid] = lineno
        route = cells["route"]
        if route not in network.route_index:
            raise InputError(
                f"line {lineno}: unknown route '{route}' — network '{network.name}' has routes "
                f"{', '.join(network.route_ids)}",
                source=src,
            )
        t = _nonnegative(cells["scheduled_departure_s"], "scheduled_departure_s", lineno, src)
        ids.append(fid)
        routes.append(network.route_index[route])
        times.append(t)
        if has_speed:
            speeds.append(_cruise_speed(cells["cruise_speed_kt"], network, lineno, src))
    schedule = Schedule(
        np.array(ids, dtype=object),
        np.array(routes, dtype=np.int64),
        np.array(times, dtype=float),
        np.array(speeds) if has_speed else None,
    )
    return schedule.sorted()


def save_schedule(schedule: Schedule, network: Network, path: str | Path) -> None:
    """Write ``schedule`` as a demand CSV (speeds in knots when known)."""
    with Path(path).open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        header = list(REQUIRED_COLUMNS)
        if schedule.cruise_speed_mps is not None:
            header.append("cruise_speed_kt")
        writer.writerow(header)
        for k in range(len(schedule)):
            row = [
                schedule.flight_id[k],
                network.routes[int(schedule.route[k])].id,
                f"{schedule.scheduled_departure_s[k]:.3f}",
            ]
            if schedule.cruise_speed_mps is not None:
                row.append(f"{schedule.cruise_speed_mps[k] / KT_TO_MPS:.6g}")
            writer.writerow(row)


def _nonnegative(text: str, column: str, lineno: int, src: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(
            f"line {lineno}: {column} '{text}' is not a number (seconds, e.g. 42.5)", source=src
        ) from None
    if not math.isfinite(value) or value < 0:
        raise InputError(
            f"line {lineno}: {column} must be a finite time >= 0 s (got {text})", source=src
        )
    return value


def _cruise_speed(text: str, network: Network, lineno: int, src: str) -> float:
    try:
        kt = float(text)
    except ValueError:
        raise InputError(
            f"line {lineno}: cruise_speed_kt '{text}' is not a number (knots)", source=src
        ) from None
    ac = network.aircraft
    mps = kt * KT_TO_MPS
    if not math.isfinite(kt) or not ac.min_speed_mps - 1e-9 <= mps <= ac.max_speed_mps + 1e-9:
        raise InputError(
            f"line {lineno}: cruise_speed_kt {text} lies outside the aircraft envelope "
            f"[{ac.min_speed_mps / KT_TO_MPS:.6g}, {ac.max_speed_mps / KT_TO_MPS:.6g}] kt",
            source=src,
        )
    return mps

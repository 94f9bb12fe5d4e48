"""Demand CSV files: ``flight_id,route,scheduled_departure_s[,cruise_speed_kt]``."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from deconflict.airspace.network import Network
from deconflict.airspace.textfile import check_id, decimal, read_text, shown
from deconflict.demand.schedule import Schedule
from deconflict.errors import InputError
from deconflict.units import KT_TO_MPS

REQUIRED_COLUMNS = ("flight_id", "route", "scheduled_departure_s")
OPTIONAL_COLUMNS = ("cruise_speed_kt",)
MAX_DEPARTURE_S = 30 * 86_400.0
"""Latest scheduled departure a demand file may give [s] (30 days)."""


def load_schedule(path: str | Path, network: Network) -> Schedule:
    """Read and validate a demand CSV against ``network``.

    The file must be UTF-8 (a byte-order mark is allowed). The header names each
    column once and no others (an unknown column is an error, not ignored: it is most
    often a typo of a known one). Numbers are plain decimals; times lie in
    [0, :data:`MAX_DEPARTURE_S`] s, speeds in the network's aircraft envelope; flight ids
    follow :func:`~deconflict.airspace.textfile.check_id` (no control characters, at most
    64 characters, not starting with ``= + - @``).

    Raises:
        InputError: naming the file, the line, the column and the fix.
    """
    path = Path(path)
    src = str(path)
    rows = _read_rows(path)
    if not rows:
        raise InputError(
            "the demand file is empty: it needs a header "
            f"'{','.join(REQUIRED_COLUMNS)}' and at least one flight",
            source=src,
        )
    col = _columns(rows[0], src)
    if len(rows) == 1:
        raise InputError("the demand file has a header but no flights", source=src)
    has_speed = "cruise_speed_kt" in col
    ids: list[str] = []
    routes: list[int] = []
    times: list[float] = []
    speeds: list[float] = []
    seen: dict[str, int] = {}
    for lineno, row in rows[1:]:
        if len(row) != len(col):
            raise InputError(
                f"line {lineno}: {len(row)} fields but the header has {len(col)}", source=src
            )
        cells = {h: row[i].strip() for h, i in col.items()}
        fid = check_id(cells["flight_id"], f"line {lineno}: flight_id", src)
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
                f"line {lineno}: unknown route {shown(route)} — network '{network.name}' has "
                f"routes {', '.join(network.route_ids)}",
                source=src,
            )
        ids.append(fid)
        routes.append(network.route_index[route])
        times.append(_departure(cells["scheduled_departure_s"], lineno, src))
        if has_speed:
            speeds.append(_cruise_speed(cells["cruise_speed_kt"], network, lineno, src))
    schedule = Schedule(
        np.array(ids, dtype=object),
        np.array(routes, dtype=np.int64),
        np.array(times, dtype=float),
        np.array(speeds) if has_speed else None,
    )
    return schedule.sorted()


def _read_rows(path: Path) -> list[tuple[int, list[str]]]:
    """(line number, cells) of every non-blank record of the CSV at ``path``."""
    text = read_text(path, "demand file")
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    rows = []
    try:
        for row in reader:
            if any(cell.strip() for cell in row):
                rows.append((reader.line_num, row))
    except csv.Error as exc:
        raise InputError(
            f"line {reader.line_num}: not valid CSV ({exc})", source=str(path)
        ) from None
    return rows


def _columns(first: tuple[int, list[str]], src: str) -> dict[str, int]:
    """Column name -> position, from the header row; every column known and named once."""
    lineno, cells = first
    header = [h.strip() for h in cells]
    allowed = (
        f"the header must contain {', '.join(REQUIRED_COLUMNS)} "
        f"(optional: {', '.join(OPTIONAL_COLUMNS)})"
    )
    col: dict[str, int] = {}
    for i, name in enumerate(header):
        if name in col:
            raise InputError(
                f"line {lineno}: column '{name}' appears twice (columns {col[name] + 1} and "
                f"{i + 1}); keep one",
                source=src,
            )
        if name not in REQUIRED_COLUMNS + OPTIONAL_COLUMNS:
            label = f"unknown column {shown(name)}" if name else f"column {i + 1} has no name"
            raise InputError(f"line {lineno}: {label}; {allowed}", source=src)
        col[name] = i
    for name in REQUIRED_COLUMNS:
        if name not in col:
            raise InputError(f"line {lineno}: missing column '{name}'; {allowed}", source=src)
    return col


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


def _departure(text: str, lineno: int, src: str) -> float:
    where = f"line {lineno}: "
    value = decimal(text, "scheduled_departure_s", where, src, "seconds")
    if not 0.0 <= value <= MAX_DEPARTURE_S:
        raise InputError(
            f"{where}scheduled_departure_s must be a time >= 0 s and at most "
            f"{MAX_DEPARTURE_S:.0f} s (30 days) (got {text})",
            source=src,
        )
    return value


def _cruise_speed(text: str, network: Network, lineno: int, src: str) -> float:
    kt = decimal(text, "cruise_speed_kt", f"line {lineno}: ", src, "knots")
    ac = network.aircraft
    mps = kt * KT_TO_MPS
    if not ac.min_speed_mps - 1e-9 <= mps <= ac.max_speed_mps + 1e-9:
        raise InputError(
            f"line {lineno}: cruise_speed_kt {text} lies outside the aircraft envelope "
            f"[{ac.min_speed_mps / KT_TO_MPS:.6g}, {ac.max_speed_mps / KT_TO_MPS:.6g}] kt",
            source=src,
        )
    return mps

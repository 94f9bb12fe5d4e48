"""The memory a batch of episodes needs, checked before anything is allocated.

With the sparse pair state (:class:`~deconflict.sim.separation.SeparationMonitor`) memory is
linear in the flights: the per-flight state and step buffers, the schedule, and the tables
built from the result. A demand too large for the limit is refused with the estimate, before
the simulation starts, rather than killed by the system half-way.
"""

from __future__ import annotations

import os
from pathlib import Path

from deconflict.errors import InputError

PAIR_MEMORY_LIMIT_GIB = 8.0
"""Largest pair state a batch may allocate [GiB] (also at most half the physical memory);
the environment variable ``DECONFLICT_PAIR_MEMORY_GIB`` sets another limit. The same limit
bounds the per-flight memory (:func:`check_flight_memory`)."""


def pair_memory_limit_bytes() -> int:
    """The pair-state limit: :data:`PAIR_MEMORY_LIMIT_GIB` (or the environment's), and at most
    half of the physical memory where the system reports it."""
    text = os.environ.get("DECONFLICT_PAIR_MEMORY_GIB")
    try:
        gib = float(text) if text else PAIR_MEMORY_LIMIT_GIB
    except ValueError:
        raise InputError(
            f"DECONFLICT_PAIR_MEMORY_GIB must be a number of GiB (got '{text}')"
        ) from None
    limit = int(gib * 2**30)
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        physical = 0
    return min(limit, physical // 2) if physical > 0 else limit


BYTES_PER_FLIGHT = 4 * 1024
"""Peak bytes per flight of a simulated episode, tables included, rounded up:
``benchmarks/city_scale.py`` measured about 3.7 kB per flight for a 1,000,000-flight day on
``dfw-city-v1`` (3,769 MiB peak RSS less about 200 MiB for the interpreter and libraries;
16 separation events per flight, most of it the event log and its table), and 1.6 kB per
flight between its 3,000- and 10,000-flight episodes (198 and 209 MiB; 2–5 events per
flight). Events grow with the traffic density, so this is a guide, not a bound."""
BYTES_PER_SLOT_FLIGHT = 100
"""Extra bytes per flight when every flight has a simulated slot (step buffers, slot map)."""


def flight_memory_bytes(batch: int, n_flights: int, slots: bool) -> int:
    """Estimated peak bytes of ``batch`` episodes of up to ``n_flights`` flights; ``slots``:
    one simulated slot per flight (no slot reuse)."""
    per = BYTES_PER_FLIGHT + (BYTES_PER_SLOT_FLIGHT if slots else 0)
    return batch * n_flights * per


def check_flight_memory(batch: int, n_flights: int, slots: bool = True) -> None:
    """Refuse, before allocating, a batch whose flights would not fit the memory limit
    (:func:`pair_memory_limit_bytes`).

    Raises:
        InputError: with the estimate, the limit and the way around it.
    """
    need, limit = flight_memory_bytes(batch, n_flights, slots), pair_memory_limit_bytes()
    if need > limit:
        raise InputError(
            f"{batch} episode(s) of up to {n_flights:,} flights need about "
            f"{need / 2**30:,.2f} GiB ({flight_memory_bytes(1, 1, slots)} bytes per flight), "
            f"above the memory limit of {limit / 2**30:.2f} GiB (min of "
            f"{PAIR_MEMORY_LIMIT_GIB:g} GiB and half the physical memory; "
            "DECONFLICT_PAIR_MEMORY_GIB sets another): split the demand file, fly fewer "
            "flights per episode (--flights-per-route) or fewer episodes together (--batch-size)"
        )


BYTES_PER_CSV_ROW = 600
"""Peak bytes per row while a demand CSV is read (its text, and a list of cells per row)."""


def check_demand_file(path: str | Path) -> None:
    """Refuse a demand file whose flights would not fit the memory limit, before reading it:
    its records are counted from the newlines (1 MiB at a time), not parsed.

    Raises:
        InputError: naming the file, its flights, the estimate and the limit.
    """
    path = Path(path)
    lines = 0
    try:
        with path.open("rb") as fh:
            while chunk := fh.read(1 << 20):
                lines += chunk.count(b"\n")
    except OSError:
        return  # the reader says what is wrong with the file itself
    flights = max(lines - 1, 0)  # the header
    per = BYTES_PER_FLIGHT + BYTES_PER_CSV_ROW
    need, limit = flights * per, pair_memory_limit_bytes()
    if need > limit:
        raise InputError(
            f"about {flights:,} flights: reading and simulating them needs about "
            f"{need / 2**30:,.2f} GiB ({per} bytes per flight), above the memory limit of "
            f"{limit / 2**30:.2f} GiB (min of {PAIR_MEMORY_LIMIT_GIB:g} GiB and half the "
            "physical memory; DECONFLICT_PAIR_MEMORY_GIB sets another): split the demand "
            "file into several (each --demand file is one run)",
            source=str(path),
        )

"""The memory a batch of episodes needs, checked before anything is allocated.

With the sparse pair state (:class:`~deconflict.sim.separation.SeparationMonitor`) memory is
linear in the flights: the per-flight state and step buffers, the schedule, and the tables
built from the result. A demand too large for the limit is refused with the estimate, before
the simulation starts, rather than killed by the system half-way.
"""

from __future__ import annotations

from deconflict.errors import InputError
from deconflict.sim.separation import PAIR_MEMORY_LIMIT_GIB, pair_memory_limit_bytes

BYTES_PER_FLIGHT = 1024
"""Peak bytes per flight of a simulated episode, tables included, rounded up from the
measurement in ``benchmarks/city_scale.py`` (about 500 bytes: per-flight state ~140, step
buffers ~90, schedule and flight ids ~150, flight table ~160)."""
BYTES_PER_SLOT_FLIGHT = 100
"""Extra bytes per flight when every flight has a simulated slot (step buffers, slot map)."""


def flight_memory_bytes(batch: int, n_flights: int, slots: bool) -> int:
    """Estimated peak bytes of ``batch`` episodes of up to ``n_flights`` flights; ``slots``:
    one simulated slot per flight (no slot reuse)."""
    per = BYTES_PER_FLIGHT + (BYTES_PER_SLOT_FLIGHT if slots else 0)
    return batch * n_flights * per


def check_flight_memory(batch: int, n_flights: int, slots: bool = True) -> None:
    """Refuse, before allocating, a batch whose flights would not fit the memory limit
    (:func:`~deconflict.sim.separation.pair_memory_limit_bytes`).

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

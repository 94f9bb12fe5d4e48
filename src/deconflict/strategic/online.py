"""Heuristic DCB inside a running simulation: admit unscheduled flights as they ask to depart.

A flight whose release is +inf in its :class:`~deconflict.sim.Episode` has not been
planned: it asks to depart at its scheduled time S_f. At every decision instant
t ≥ S_f the hook answers with :meth:`DCBBook.admit` — the earliest release ≥ t that
keeps departure separation to every flight booked at its origin and room in every
window it will occupy — and the simulator releases it then. Flights with a finite
release are booked when the hook is made, so inserted demand fits around the plan.

This is the one module of :mod:`deconflict.strategic` that imports the simulator:
a hook must speak :class:`~deconflict.sim.Controls`. The simulator itself never
imports the strategic layer.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from deconflict.airspace.network import Network
from deconflict.sim.state import WAITING, Controls, Episode, HookFactory, TrafficState
from deconflict.strategic.heuristic import DCBBook
from deconflict.strategic.options import StrategicOptions
from deconflict.strategic.problem import build_problem
from deconflict.strategic.verify import verify_plan


class OnlineDCBHook:
    """Decision hook that releases unplanned flights of a batch by online heuristic DCB."""

    def __init__(
        self,
        episodes: Sequence[Episode],
        network: Network,
        options: StrategicOptions,
        *,
        fifo: bool = False,
    ) -> None:
        """Book every planned flight of every episode.

        Args:
            episodes: the batch, in simulator order.
            network: the route network.
            options: DCB options (capacity, window, Δ, ETA mode).
            fifo: admit an unplanned flight only behind every flight booked at its origin
                (Algorithm 1's vertiport queue) instead of into any gap of Δ on both sides.
        """
        self.fifo = fifo
        self.books: list[DCBBook] = []
        self._pending: list[list[int]] = []
        for ep in episodes:
            book = DCBBook(build_problem(ep.schedule, network, options))
            planned = np.flatnonzero(np.isfinite(ep.release_s))
            for f in planned[np.argsort(ep.release_s[planned], kind="stable")]:
                book.book(int(f), float(ep.release_s[f]))
            unplanned = np.flatnonzero(~np.isfinite(ep.release_s))
            order = np.argsort(ep.schedule.scheduled_departure_s[unplanned], kind="stable")
            self.books.append(book)
            self._pending.append([int(f) for f in unplanned[order][::-1]])  # next request last

    def __call__(self, t_s: float, state: TrafficState) -> Controls | None:
        """Admit every unplanned flight whose request time has come; None if there is none."""
        release = np.full(state.shape, np.nan)
        changed = False
        for b, (book, pending) in enumerate(zip(self.books, self._pending, strict=True)):
            scheduled = book.problem.scheduled_s
            while pending and scheduled[pending[-1]] <= t_s:
                f = pending.pop()
                if state.status[b, f] == WAITING:
                    release[b, f] = book.admit(f, t_s, fifo=self.fifo)
                    changed = True
        return Controls(release_s=release) if changed else None

    def verify(self) -> None:
        """Check every episode's booked plan (all flights admitted) with :func:`verify_plan`."""
        for book in self.books:
            verify_plan(book.problem, book.release_s, "online heuristic")


def online_hook_factory(
    network: Network, options: StrategicOptions, *, fifo: bool = False
) -> HookFactory:
    """A :data:`~deconflict.sim.state.HookFactory` making one :class:`OnlineDCBHook` per batch."""

    def make(
        episodes: Sequence[Episode], seeds: Sequence[np.random.SeedSequence]
    ) -> Sequence[OnlineDCBHook]:
        return [OnlineDCBHook(episodes, network, options, fifo=fifo)]

    return make

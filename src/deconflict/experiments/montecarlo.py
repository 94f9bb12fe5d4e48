"""Monte Carlo episodes: one root seed, one child seed per run, results as tidy tables.

Episode k's demand and cruise speeds depend only on child k of
``SeedSequence(seed)``, and the simulator has no randomness of its own, so the
tables are identical whatever the batch size or the number of workers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from deconflict.airspace.network import Network
from deconflict.demand.od import ODDemand, generate_od_schedule
from deconflict.demand.schedule import DEMAND_LEVELS_S, Schedule, generate_schedule
from deconflict.demand.uncertainty import Uncertainty
from deconflict.errors import InputError
from deconflict.metrics.tables import episode_table, event_table, flight_table, result_samples
from deconflict.sim.simulator import SimConfig, SimResult, Simulator, Trajectories
from deconflict.sim.state import Episode, HookFactory
from deconflict.strategic.registry import Planner, StrategicOptions, make_planner


@dataclass(frozen=True)
class DemandSpec:
    """Where each episode's flights come from: a generator, one fixed schedule for every
    episode, or one schedule per episode (many demand files in one call)."""

    generator: str = "beta"
    """Departure-time generator (``beta``, ``poisson``, ``uniform``)."""
    interval_s: float = DEMAND_LEVELS_S["high"]
    """Mean inter-departure time λ per route [s]."""
    flights_per_route: int = 10
    """Flights per route and episode."""
    schedule: Schedule | None = None
    """A fixed schedule used by every episode (cruise speeds drawn per episode if absent)."""
    schedules: tuple[Schedule, ...] = ()
    """One schedule per episode: run k flies ``schedules[k]`` (exactly as many runs)."""
    sources: tuple[str, ...] = ()
    """Where each of ``schedules`` came from (a file name), for the episode table."""
    od: ODDemand | None = None
    """An origin-destination demand model: each episode draws its own day of it (``generator``,
    ``interval_s`` and ``flights_per_route`` are then unused)."""

    def draw(self, network: Network, rng: np.random.Generator, run: int = 0) -> Schedule:
        """Run ``run``'s schedule, with cruise speeds."""
        if self.schedules:
            if not 0 <= run < len(self.schedules):
                raise InputError(f"run {run} has no demand table: {len(self.schedules)} were given")
            return self.schedules[run].with_cruise_speeds(network, rng)
        if self.schedule is not None:
            return self.schedule.with_cruise_speeds(network, rng)
        if self.od is not None:
            return generate_od_schedule(self.od, network, rng)
        return generate_schedule(
            network,
            rng,
            generator=self.generator,
            interval_s=self.interval_s,
            flights_per_route=self.flights_per_route,
        )


@dataclass(frozen=True)
class MonteCarloSpec:
    """A Monte Carlo study of one configuration."""

    network: Network
    demand: DemandSpec = field(default_factory=DemandSpec)
    sim: SimConfig = field(default_factory=SimConfig)
    planner: Planner = field(default_factory=lambda: make_planner("separation", StrategicOptions()))
    hooks: HookFactory | None = None
    runs: int = 30
    """Episodes."""
    seed: int = 0
    """Root seed; episode k uses child k of ``SeedSequence(seed)``."""
    first_run: int = 0
    """Number of the first episode: a study split into chunks runs episodes
    ``first_run .. first_run + runs - 1``, each with its own child seed."""
    batch_size: int = 256
    """Episodes simulated together (memory/speed trade-off; results do not depend on it)."""
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    """How the flown departures and speeds differ from the planned ones (off by default)."""

    def __post_init__(self) -> None:
        if self.runs < 1:
            raise InputError(f"runs must be >= 1 (got {self.runs})")
        if self.first_run < 0:
            raise InputError(f"first run must be >= 0 (got {self.first_run})")
        if self.batch_size < 1:
            raise InputError(f"batch size must be >= 1 (got {self.batch_size})")
        tables = len(self.demand.schedules)
        if tables and self.first_run + self.runs > tables:
            raise InputError(
                f"{tables} demand tables give {tables} runs, not "
                f"{self.first_run + self.runs}: one run per table"
            )


@dataclass
class MonteCarloResult:
    """Tables of a Monte Carlo study."""

    flights: pd.DataFrame
    """One row per flight (see :func:`flight_table`)."""
    events: pd.DataFrame
    """Separation-event log (see :func:`event_table`)."""
    episodes: pd.DataFrame
    """One row per episode (see :func:`episode_table`)."""
    airborne_steps: int = 0
    """Aircraft-steps simulated."""
    trajectories: list[Trajectories] = field(default_factory=list)
    """Recorded trajectories per batch, when the sim config asks for them."""


@dataclass(frozen=True)
class BatchOutput:
    """Tables of one batch of episodes, numbered globally."""

    first_episode: int
    result: SimResult | None
    """The simulator's result; None for a batch read back from a run folder."""
    flights: pd.DataFrame
    events: pd.DataFrame
    episodes: pd.DataFrame
    airborne_steps: int = 0
    """Aircraft-steps simulated for this batch."""
    cached: bool = False
    """Read back from a run folder rather than simulated (nothing to save again)."""


BatchCache = Callable[[int, int], "BatchOutput | None"]
"""Given a batch's first episode and size, its tables from an earlier, interrupted run (or
None to simulate it)."""


def episode_seeds(seed: int, runs: int, first: int = 0) -> list[np.random.SeedSequence]:
    """The child seeds of runs ``first .. first + runs - 1``.

    Child k is ``SeedSequence(seed, spawn_key=(k,))``, the same as
    ``SeedSequence(seed).spawn(n)[k]`` for any n > k, so a run's seed does not
    depend on how a study is split into chunks.
    """
    return [np.random.SeedSequence(seed, spawn_key=(k,)) for k in range(first, first + runs)]


def plan_episode(spec: MonteCarloSpec, seq: np.random.SeedSequence) -> tuple[Episode, Episode]:
    """One episode as planned (nominal schedule, planned releases) and as flown (with the
    spec's ETA uncertainty; the same episode when there is none)."""
    rng = np.random.default_rng(seq)
    schedule = spec.demand.draw(spec.network, rng, int(seq.spawn_key[-1]))
    plan = spec.planner(schedule, spec.network)
    planned = Episode(schedule, plan.release_s)
    if not spec.uncertainty.active:
        return planned, planned
    # its own stream (child 1 of the run's seed): the demand draws above stay the same
    noise = np.random.default_rng(
        np.random.SeedSequence(seq.entropy, spawn_key=(*seq.spawn_key, 1))
    )
    flown, release = spec.uncertainty.apply(schedule, plan.release_s, noise, spec.network.aircraft)
    return planned, Episode(flown, release)


def build_episode(spec: MonteCarloSpec, seq: np.random.SeedSequence) -> Episode:
    """Draw one episode's demand and plan its releases (as flown)."""
    return plan_episode(spec, seq)[1]


def iter_batches(spec: MonteCarloSpec, cache: BatchCache | None = None) -> Iterator[BatchOutput]:
    """Simulate the study batch by batch, yielding each batch's tables as it finishes
    (batches that ``cache`` has are yielded from it instead)."""
    seeds = episode_seeds(spec.seed, spec.runs, spec.first_run)
    simulator = Simulator(spec.network, spec.sim)
    spd = spec.sim.steps_per_decision
    for offset in range(0, spec.runs, spec.batch_size):
        batch_seeds = seeds[offset : offset + spec.batch_size]
        start = spec.first_run + offset
        kept = cache(start, len(batch_seeds)) if cache is not None else None
        if kept is not None:
            yield kept
            continue
        episodes = [build_episode(spec, s) for s in batch_seeds]
        hooks = spec.hooks(episodes, batch_seeds) if spec.hooks else ()
        result = simulator.run(episodes, hooks)
        flights = flight_table(result, spec.network, episode_offset=start)
        events = event_table(result, episode_offset=start)
        table = episode_table(
            flights,
            events,
            spd,
            len(episodes),
            episode_offset=start,
            samples=result_samples(result),
        )
        table.insert(1, "seed_entropy", [str(s.entropy) for s in batch_seeds])
        table.insert(2, "seed_spawn_key", [s.spawn_key[-1] for s in batch_seeds])
        if spec.demand.sources:
            table.insert(
                3, "demand_source", [spec.demand.sources[s.spawn_key[-1]] for s in batch_seeds]
            )
        yield BatchOutput(start, result, flights, events, table, result.airborne_steps)


def run_monte_carlo(
    spec: MonteCarloSpec,
    on_batch: Callable[[BatchOutput], None] | None = None,
    cache: BatchCache | None = None,
    keep_tables: bool = True,
) -> MonteCarloResult:
    """Run the whole study; ``on_batch`` sees every batch as it finishes (saving, progress);
    batches that ``cache`` has are read from it, not simulated.

    ``keep_tables=False`` streams: each batch's flight and event tables (and recorded
    trajectories) go to ``on_batch`` and are dropped, and the result keeps only the episode
    rows (its ``flights`` and ``events`` are empty, ``trajectories`` too). A caller that saves
    the batches and summarises the episodes (``simulate``, the study tasks) then never holds
    a study's flights and events at once, nor the concatenated copy of them.
    """
    flights, events, episodes, trajectories = [], [], [], []
    steps = 0
    for out in iter_batches(spec, cache):
        if on_batch is not None:
            on_batch(out)
        if keep_tables:
            flights.append(out.flights)
            events.append(out.events)
        episodes.append(out.episodes)
        steps += out.airborne_steps
        if keep_tables and out.result is not None and out.result.trajectories is not None:
            trajectories.append(out.result.trajectories)
    return MonteCarloResult(
        flights=pd.concat(flights, ignore_index=True) if flights else pd.DataFrame(),
        events=pd.concat(events, ignore_index=True) if events else pd.DataFrame(),
        episodes=pd.concat(episodes, ignore_index=True),
        airborne_steps=steps,
        trajectories=trajectories,
    )

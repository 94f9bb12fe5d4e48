"""``deconflict demand``: draw a flight schedule table and write it as CSV."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from deconflict.cli import app
from deconflict.cli.common import (
    FlightsOpt,
    GeneratorOpt,
    IntervalOpt,
    LevelOpt,
    ScenarioOpt,
    SeedOpt,
    console,
    interval,
    output_path,
    scenario,
)


@app.command("demand")
def demand(
    scenario_name: ScenarioOpt = "icm-paper-v1",
    level: LevelOpt = None,
    interval_s: IntervalOpt = None,
    generator: GeneratorOpt = "beta",
    flights_per_route: FlightsOpt = 10,
    seed: SeedOpt = 0,
    out: Annotated[Path, typer.Option(help="CSV file to write.")] = Path("demand.csv"),
) -> None:
    """Draw one flight schedule table (SPEC §1) and write it as a demand CSV."""
    import numpy as np

    from deconflict.demand import generate_schedule, save_schedule

    net = scenario(scenario_name)
    lam = interval(level, interval_s)
    output_path(out, "the demand file")
    schedule = generate_schedule(
        net,
        np.random.default_rng(seed),
        generator=generator,
        interval_s=lam,
        flights_per_route=flights_per_route,
    )
    save_schedule(schedule, net, out)
    console.print(
        f"{len(schedule)} flights ({flights_per_route} per route, {generator}, λ = {lam:g} s, "
        f"seed {seed}) written to {out}"
    )

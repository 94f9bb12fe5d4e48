"""Options and helpers shared by several commands."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console

from deconflict.demand.levels import DEMAND_LEVELS_S, resolve_interval_s
from deconflict.errors import InputError

if TYPE_CHECKING:
    from deconflict.airspace import Network

console = Console()

ScenarioOpt = Annotated[
    str,
    typer.Option(
        "--scenario", "-s", help="Built-in scenario name or path of a network .toml file."
    ),
]
LevelOpt = Annotated[
    str | None,
    typer.Option(
        help=f"Demand level: {', '.join(f'{k} (λ={v:g} s)' for k, v in DEMAND_LEVELS_S.items())}."
    ),
]
IntervalOpt = Annotated[
    float | None,
    typer.Option(
        "--interval", help="Custom mean inter-departure time λ per route (s); overrides --level."
    ),
]
GeneratorOpt = Annotated[
    str, typer.Option(help="Departure-time generator: beta (SPEC default), poisson, uniform.")
]
FlightsOpt = Annotated[int, typer.Option(help="Flights per route and episode.")]
SeedOpt = Annotated[int, typer.Option(help="Root random seed.")]


def scenario(name: str) -> Network:
    """Load a scenario, as the CLI does everywhere."""
    from deconflict.airspace import load_scenario

    return load_scenario(name)


def interval(level: str | None, interval_s: float | None) -> float:
    """λ [s] from --level / --interval."""
    return resolve_interval_s(level, interval_s)


def print_json(data: Any) -> None:
    """One JSON object on stdout (NaN -> null), nothing else."""
    from deconflict.experiments.rundir import to_jsonable

    typer.echo(json.dumps(to_jsonable(data)))


def limit_threads() -> None:
    """Keep numeric libraries to one thread: our parallelism is over episodes, not inside BLAS."""
    from deconflict import threads

    threads.limit_threads()


def output_path(path: Path | None, what: str) -> Path | None:
    """Check that the folder of an output file exists."""
    if path is not None and not path.parent.exists():
        raise InputError(f"cannot write {what} '{path}': folder '{path.parent}' does not exist")
    return path


BasisOpt = Annotated[
    str,
    typer.Option(
        help="Basis of the safety numbers: default (exact, consistent estimator, collisions end "
        "both flights) or paper (the authors' counting: 5 s instants, hours to N_2 + 100 m, "
        "follower deleted, P = 5.038e-3)."
    ),
]
OnMacOpt = Annotated[
    str | None,
    typer.Option(
        "--on-mac",
        help="At a MAC: remove-both, remove-follower or continue (default: the basis' own: "
        "remove-both on default, remove-follower on paper).",
    ),
]
PMacOpt = Annotated[
    str | None,
    typer.Option(
        "--p-mac",
        help="P(MAC|NMAC): a number (on the basis' own count; VALUE:BASIS to name it), 'paper', "
        "or a pmac.json from 'experiment pmac'. Default: the value stored with the scenario "
        "(paper basis: 5.038e-3).",
    ),
]


def mac_model(
    p_mac: str | None, basis_name: str, scenario_source: str, network: Network, beta: float
) -> Any:
    """The MAC model of a command: the scenario's stored P values and ``--p-mac`` on top."""
    from deconflict.airspace.scenarios import safety_constants_path
    from deconflict.metrics.basis import get_basis, resolve_mac_model

    return resolve_mac_model(
        p_mac,
        get_basis(basis_name),
        network.name,
        safety_constants_path(scenario_source),
        fallback=safety_constants_path("icm-paper-v1"),
        beta=beta,
    )

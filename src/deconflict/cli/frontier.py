"""``deconflict experiment strategic-frontier``: ground delay against estimated MACs for every
strategic planner × tactical method × ETA uncertainty × demand level (issue 12 part 5).

Registered on the ``experiment`` group by :mod:`deconflict.cli.experiment`. The grid's lists
are parsed and checked here, before numpy and pandas load.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from deconflict.checks import POSITIVE_INT, Range
from deconflict.cli import grid
from deconflict.cli.common import (
    DepartureErrorOpt,
    OverwriteOpt,
    SpeedFactorSdOpt,
    console,
    uncertainty,
)
from deconflict.cli.grid_options import GridOptions, run_study
from deconflict.errors import InputError
from deconflict.experiments.experiment import TACTICAL_METHOD_NAMES
from deconflict.experiments.paper import LEVELS, PAPER_SCENARIO
from deconflict.strategic.options import MIN_DISTANCE_M, MIN_SPACING_S

if TYPE_CHECKING:
    import pandas as pd


def parse_values(text: str, what: str, allowed: Range, integer: bool = False) -> list[float]:
    """``none`` (no such planner), or comma-separated values, each in ``allowed``; integers
    may be ranges (``1-11``). Sorted, without repeats."""
    if text.strip().lower() == "none":
        return []
    values: set[float] = set()
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        lo, sep, hi = part.partition("-") if integer else (part, "", "")
        try:
            a = int(lo) if integer else float(lo)
            b = int(hi) if sep else a
        except ValueError:
            kind = "an integer or a range like 1-11" if integer else "a number"
            raise InputError(f"{what} '{text}': '{part}' is not {kind}") from None
        if b < a:
            raise InputError(f"{what} range '{part}' is empty: write it low-high")
        for v in range(int(a), int(b) + 1) if integer else (a,):
            allowed.check(what, v)
            values.add(v)
    if not values:
        raise InputError(f"{what} '{text}' names no value: give values or 'none'")
    return sorted(values)


def _names(text: str, known: tuple[str, ...], what: str) -> list[str]:
    names = list(dict.fromkeys(p.strip() for p in text.split(",") if p.strip()))
    for name in names or [""]:
        if name not in known:
            raise InputError(f"unknown {what} '{name}': use one of {', '.join(known)}")
    return names


def frontier_cmd(
    ctx: typer.Context,
    levels: Annotated[str, typer.Option(help="Demand levels, comma-separated.")] = (
        "high,medium,low"
    ),
    tactical: Annotated[str, typer.Option(help="Tactical methods, comma-separated.")] = (
        "none,rule,marl"
    ),
    capacities: Annotated[
        str,
        typer.Option(
            help="Window DCB (optimal MILP) capacities: a range 1-11, a list, or none. Each >= 1."
        ),
    ] = "1-11",
    spacings: Annotated[
        str,
        typer.Option(
            help="Minimum time spacings at every resource (online heuristic, no window "
            f"capacity), comma-separated seconds, or none. Each {MIN_SPACING_S}."
        ),
    ] = "5,10,15,20,30",
    distances: Annotated[
        str,
        typer.Option(
            help="Separation distances of conflict-free plans (first come, first served), "
            f"comma-separated metres, or none. Each {MIN_DISTANCE_M}."
        ),
    ] = "150,300,500,1000",
    planners: Annotated[
        Path | None,
        typer.Option(
            help="TOML file of more planners, one [[planner]] table each (label, method, "
            "family, capacity, StrategicOptions fields), e.g. robust variants."
        ),
    ] = None,
    departure_error: DepartureErrorOpt = "normal:15",
    speed_factor_sd: SpeedFactorSdOpt = 0.03,
    runs: grid.RunsOpt = 30,
    seed: grid.SeedOpt = 0,
    workers: grid.WorkersOpt = None,
    backend: grid.BackendOpt = "local",
    address: grid.AddressOpt = None,
    chunk: grid.ChunkOpt = 10,
    p_mac: grid.PMacOpt = None,
    pmac_runs: grid.PMacRunsOpt = 200,
    detection: grid.DetectionOpt = "forward",
    model: grid.ModelOpt = None,
    out: Annotated[
        Path | None, typer.Option(help="Study folder (default runs/strategic-frontier).")
    ] = None,
    overwrite: OverwriteOpt = False,
) -> None:
    """Mean ground delay against estimated MACs (both bases, TLS verdicts) for window DCB,
    spacing and conflict-free plans × tactical methods, without and with ETA uncertainty;
    the least-delay configuration meeting the TLS; one Pareto figure per demand level."""
    lv = _names(levels, LEVELS, "demand level")
    methods = _names(tactical, TACTICAL_METHOD_NAMES, "tactical method")
    caps = [int(c) for c in parse_values(capacities, "--capacities", POSITIVE_INT, True)]
    spaced = parse_values(spacings, "--spacings", MIN_SPACING_S)
    dists = parse_values(distances, "--distances", MIN_DISTANCE_M)
    if model is not None and "marl" not in methods:
        raise InputError("--model is for the MARL points: add marl to --tactical")
    # P(MAC|NMAC), if estimated, on nominal unmitigated traffic of the paper's network, on
    # the default basis; the frontier's own uncertainty is one of its settings
    opts = GridOptions.parse(
        {
            **ctx.params,
            "scenario_name": PAPER_SCENARIO,
            "generator": "beta",
            "basis": "default",
            "on_mac": None,
            "departure_error": None,
            "speed_factor_sd": 0.0,
        }
    )
    noise = uncertainty(departure_error, speed_factor_sd)

    from deconflict.demand.uncertainty import Uncertainty
    from deconflict.experiments.frontier import (
        FrontierStudy,
        check_planners,
        default_planners,
        load_planners,
    )

    entries = default_planners(caps, spaced, dists)
    entries += load_planners(planners) if planners is not None else ()
    check_planners(entries)
    settings = (Uncertainty(), noise) if noise.active else (Uncertainty(),)
    study = FrontierStudy(entries, tuple(methods), tuple(lv), settings, runs, detection, opts.model)
    params = {
        "levels": lv,
        "tactical": methods,
        "planners": [[p.label, p.family, p.method, p.options_text] for p in entries],
        "uncertainties": [grid.uncertainty_meta(u) for u in settings],
    }
    done, folder, result = run_study(study, "strategic-frontier", params, opts, ctx)
    if "best" in result:
        _print_best(result["best"])
        console.print(
            f"results: {folder.path}/frontier.csv, frontier_best.csv, "
            + ", ".join(f"frontier_{level}.png" for level in lv)
        )
    grid.report_failures(done, folder.path)


def _print_best(best: pd.DataFrame) -> None:
    from rich.table import Table

    view = Table(title="least ground delay meeting the TLS (default basis; else nearest miss)")
    for col in (
        "level",
        "uncertainty",
        "tactical",
        "planner",
        "ground delay s",
        "est. MAC",
        "upper 95 %",
        "verdict",
    ):
        view.add_column(col)
    for _, r in best[best["basis"] == "default"].iterrows():
        view.add_row(
            str(r["level"]),
            str(r["uncertainty"]),
            str(r["tactical"]),
            str(r["planner"]) + ("" if r["status"] == "meets" else " (none meets)"),
            f"{r['ground_delay_s']:.1f}",
            f"{r['mac_est_per_100k_fh']:.3g}",
            f"{r['mac_est_upper95_per_100k_fh']:.3g}",
            str(r["tls_verdict"]),
        )
    console.print(view)

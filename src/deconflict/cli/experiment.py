"""``deconflict experiment``: the paper's studies on the parallel, resumable grid runner."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from deconflict.checks import Range
from deconflict.cli import app
from deconflict.cli.common import (
    DepartureErrorOpt,
    OverwriteOpt,
    ScenarioOpt,
    SpeedFactorSdOpt,
    console,
    limit_threads,
    ranged,
    uncertainty,
)
from deconflict.cli.frontier import frontier_cmd
from deconflict.cli.grid import (
    AddressOpt,
    BackendOpt,
    ChunkOpt,
    DetectionOpt,
    ModelOpt,
    RunsOpt,
    SeedOpt,
    WorkersOpt,
    check_runs,
    model_arg,
    open_study,
    parse_capacities,
    parse_names,
    report_failures,
    study_context,
    uncertainty_meta,
)
from deconflict.cli.grid_options import GridOptions, grid_options, run_study
from deconflict.errors import InputError
from deconflict.experiments.paper import LEVELS, PAPER_SCENARIO
from deconflict.metrics.basis import (
    PAPER_P_MAC_GIVEN_NMAC,
    MacModel,
)

if TYPE_CHECKING:
    import pandas as pd

    from deconflict.demand.uncertainty import Uncertainty


SWEEP_DCB_METHODS = ("milp", "heuristic")
"""Planners a capacity sweep can use: those that keep a DCB capacity."""

# Studies, tables and figures are imported inside the commands, after the options have parsed,
# so that --help and argument errors stay fast (see deconflict.cli).

experiment_app = typer.Typer(
    help="The paper's studies: P(MAC|NMAC), capacity sweep, comparison, speed curves, and "
    "the strategic frontier.",
    no_args_is_help=True,
)
app.add_typer(experiment_app, name="experiment")

# --------------------------------------------------------------------------- commands


@experiment_app.command("pmac")
def pmac_cmd(
    ctx: typer.Context,
    runs: RunsOpt = 200,
    level: Annotated[str, typer.Option(help="Demand level of the unmitigated runs.")] = "high",
    seed: SeedOpt = 0,
    workers: WorkersOpt = None,
    backend: BackendOpt = "local",
    address: AddressOpt = None,
    chunk: ChunkOpt = 50,
    scenario_name: ScenarioOpt = PAPER_SCENARIO,
    on_mac: Annotated[
        str, typer.Option("--on-mac", help="At a MAC: remove-both, remove-follower, continue.")
    ] = "remove-both",
    departure_error: DepartureErrorOpt = None,
    speed_factor_sd: SpeedFactorSdOpt = 0.0,
    out: Annotated[Path | None, typer.Option(help="Study folder (default runs/pmac).")] = None,
    overwrite: OverwriteOpt = False,
) -> None:
    """Estimate P(MAC|NMAC) from unmitigated traffic on every basis: MACs ÷ NMAC counts per
    encounter, per decision interval, per 1 s sample and per decision-instant sample, each
    with a bootstrap 95 % CI. Pass the pmac.json it writes to --p-mac."""
    check_runs(runs)
    noise = uncertainty(departure_error, speed_factor_sd)
    from deconflict.experiments.study import PmacStudy

    params = {
        "runs": runs,
        "level": level,
        "seed": seed,
        "scenario": scenario_name,
        "on_mac": on_mac,
        "uncertainty": uncertainty_meta(noise),
    }
    folder = open_study(out, "pmac", params, overwrite, ctx)
    study = PmacStudy(runs, level, on_mac, scenario_name, uncertainty=noise)
    with study_context(folder, seed, workers, backend, address, chunk) as grid:
        est = study.run(grid, MacModel(), folder.path)["pmac"]
    _print_pmac(est)
    console.print(f"results: {folder.path / 'pmac.json'}")
    report_failures(grid, folder.path)


def _print_pmac(est: dict[str, Any]) -> None:
    from rich.table import Table

    view = Table(
        title=f"P(MAC|NMAC), {est['scenario']}, {est['runs']:.0f} unmitigated runs, "
        f"{est['mac_encounters']:.0f} MACs (on-mac {est['on_mac']})"
    )
    for col in ("basis of the NMAC count", "NMAC count", "P(MAC|NMAC)", "95 % CI"):
        view.add_column(col, justify="right" if col != "basis of the NMAC count" else "left")
    for name, b in est["bases"].items():
        p = b["p_mac_given_nmac"]
        view.add_row(
            name + (" (default)" if name == est["basis"] else ""),
            f"{b['nmac']:.0f}",
            "–" if p is None else f"{p:.4g}",
            "–" if p is None else f"{b['ci95_low']:.4g}–{b['ci95_high']:.4g}",
        )
    console.print(view)
    ratio = est.get("ratio_to_paper")
    console.print(
        f"the paper's {PAPER_P_MAC_GIVEN_NMAC:.4g} was measured on 1 s samples: ours on that "
        f"basis is {'–' if ratio is None else f'{ratio:.2f}×'} the paper's"
    )


@experiment_app.command("capacity-sweep")
@grid_options
def sweep_cmd(
    ctx: typer.Context,
    *,
    capacities: Annotated[str, typer.Option(help="Capacities: a range 1-11, a list, or both.")] = (
        "1-11"
    ),
    tactical: Annotated[str, typer.Option(help="Tactical methods, comma-separated.")] = (
        "none,rule,marl"
    ),
    level: Annotated[str, typer.Option(help="Demand level.")] = "high",
    dcb_method: Annotated[
        str,
        typer.Option(
            help="DCB planner of every point: milp (optimal, the paper's) or heuristic "
            "(online; a city day in 0.1 s instead of about 90 s)."
        ),
    ] = "milp",
    shared: GridOptions,
    out: Annotated[
        Path | None, typer.Option(help="Study folder (default runs/capacity-sweep).")
    ] = None,
    overwrite: OverwriteOpt = False,
) -> None:
    """Estimated MACs against DCB capacity per tactical method, TLS verdicts with confidence,
    the largest capacity that meets the TLS."""
    from deconflict.experiments.study import SweepStudy
    from deconflict.methods import TACTICAL_METHODS

    caps = parse_capacities(capacities)
    methods = parse_names(tactical, sorted(TACTICAL_METHODS), "tactical method")
    if dcb_method not in SWEEP_DCB_METHODS:
        raise InputError(
            f"--dcb-method '{dcb_method}': use one of {', '.join(SWEEP_DCB_METHODS)} "
            "(the planners that keep a capacity)"
        )
    opts = shared
    study = SweepStudy(
        tuple(caps), tuple(methods), level=level, strategic=dcb_method, **opts.study_fields()
    )
    params: dict[str, Any] = {"capacities": caps, "tactical": methods, "level": level}
    if dcb_method != "milp":  # older study folders, all MILP, keep resuming
        params["dcb_method"] = dcb_method
    grid, folder, result = run_study(study, "capacity-sweep", params, opts, ctx)
    if "table" in result:
        _print_sweep(result["table"], result["tls"], opts.scenario == PAPER_SCENARIO)
        _print_uncertainty(opts.uncertainty)
        console.print(f"results: {folder.path}/capacity_sweep.csv, tls.csv, capacity_sweep.png")
    report_failures(grid, folder.path)


def _print_uncertainty(noise: Uncertainty) -> None:
    if noise.active:
        console.print(f"flown under ETA uncertainty: {noise.label()} (plans on the nominal one)")


def _print_sweep(table: pd.DataFrame, tls: pd.DataFrame, paper: bool) -> None:
    """The sweep table and the largest capacity meeting the TLS (beside the paper's, when
    the paper's network was flown)."""
    import pandas as pd
    from rich.table import Table

    from deconflict.experiments.report import fmt

    view = Table(
        title="estimated MACs / 100,000 fh (mean ± 95 % CI, TLS verdict"
        + ("; paper)" if paper else ")")
    )
    view.add_column("C", justify="right")
    methods = list(dict.fromkeys(table["tactical"]))
    for m in methods:
        view.add_column(m, justify="right")
    for cap, rows in table.groupby("capacity"):
        cells = []
        for m in methods:
            row = rows[rows["tactical"] == m]
            if row.empty:
                cells.append("")
                continue
            r = row.iloc[0]
            ref = r["paper_mac_est_per_100k_fh"]
            cells.append(
                fmt(r["mac_est_per_100k_fh"], r["mac_est_per_100k_fh_ci95"])
                + f" {r['tls_verdict']}"
                + ("" if ref is None or pd.isna(ref) else f" ({ref:g})")
            )
        view.add_row(str(cap), *cells)
    console.print(view)
    for _, r in tls.iterrows():
        largest = r["largest_capacity_meeting_tls"]
        ref = r["paper_largest_capacity"]
        console.print(
            f"{r['tactical']}: largest C meeting the TLS "
            f"{'none' if largest is None or pd.isna(largest) else int(largest)}"
            + (f" (paper: {'none' if ref is None or pd.isna(ref) else int(ref)})" if paper else "")
        )


@experiment_app.command("comparison")
@grid_options
def comparison_cmd(
    ctx: typer.Context,
    *,
    levels: Annotated[str, typer.Option(help="Demand levels, comma-separated.")] = (
        "high,medium,low"
    ),
    shared: GridOptions,
    out: Annotated[Path | None, typer.Option(help="Study folder (default runs/comparison).")] = (
        None
    ),
    overwrite: OverwriteOpt = False,
) -> None:
    """The paper's six-method table (no intervention, rule, MARL, DCB C=1, rule+DCB C=4,
    MARL+DCB C=7) at each demand level, every metric with its 95 % CI beside the paper's."""
    from deconflict.experiments.study import ComparisonStudy

    lv = parse_names(levels, LEVELS, "demand level")
    opts = shared
    study = ComparisonStudy(levels=tuple(lv), **opts.study_fields())
    grid, folder, result = run_study(study, "comparison", {"levels": lv}, opts, ctx)
    if "table" in result:
        _print_comparison(result["table"], lv, opts.scenario == PAPER_SCENARIO)
        _print_uncertainty(opts.uncertainty)
        console.print(
            f"results: {folder.path}/comparison.csv, comparison_summary.csv, comparison.png"
        )
    report_failures(grid, folder.path)


def _print_comparison(table: pd.DataFrame, levels: list[str], paper: bool) -> None:
    """One table per demand level (the paper's value in brackets, when its network was
    flown)."""
    import pandas as pd
    from rich.table import Table

    from deconflict.experiments.report import fmt

    metrics = [
        ("lowc_per_fh", "LoWC/fh", 1),
        ("mac_est_per_100k_fh", "est. MAC", 2),
        ("alerts_per_flight", "alerts", 1),
        ("airborne_delay_s", "air delay s", 1),
        ("ground_delay_s", "ground delay s", 1),
    ]
    for level in levels:
        view = Table(title=f"{level} demand: ours ± 95 % CI" + (" (paper)" if paper else ""))
        view.add_column("method")
        for _, label, _ in metrics:
            view.add_column(label, justify="right")
        rows = table[table["level"] == level]
        for method in dict.fromkeys(rows["method"]):
            cells = []
            for metric, _, digits in metrics:
                r = rows[(rows["method"] == method) & (rows["metric"] == metric)].iloc[0]
                ref = r["paper"]
                cells.append(
                    fmt(r["ours"], r["ci95"], digits)
                    + ("" if ref is None or pd.isna(ref) else f" ({ref:g})")
                )
            view.add_row(str(method), *cells)
        console.print(view)


@experiment_app.command("speed-curves")
def speed_cmd(
    ctx: typer.Context,
    run: Annotated[int, ranged(Range(0), "Which run (episode) of the root seed to record.")] = 0,
    seed: SeedOpt = 0,
    level: Annotated[str, typer.Option(help="Demand level.")] = "high",
    aircraft: Annotated[
        int, ranged(Range(1, 1000), "Aircraft drawn, spread over the episode's flights.")
    ] = 8,
    detection: DetectionOpt = "forward",
    model: ModelOpt = None,
    out: Annotated[
        Path | None, typer.Option(help="Study folder (default runs/speed-curves).")
    ] = None,
    overwrite: OverwriteOpt = False,
) -> None:
    """Speed against time of 8 aircraft, rule-based (ours and the authors' preset) vs MARL."""
    limit_threads()
    if run < 0:
        raise InputError(f"--run must be >= 0 (got {run})")
    from deconflict.experiments.speed import run_speed_curves

    model_path = model_arg(model, detection)
    recorded = ("run", "seed", "level", "aircraft", "detection")
    params = {**{k: ctx.params[k] for k in recorded}, "model": model_path}
    folder = open_study(out, "speed-curves", params, overwrite, ctx).path
    t0 = time.perf_counter()
    path = run_speed_curves(folder, seed, run, level, aircraft, detection, model_path)
    console.print(
        f"speed curves written to {path} ({time.perf_counter() - t0:.1f} s); "
        f"recordings in {folder}/rule, rule-paper, marl (replayable)"
    )


# The frontier lives in its own module (cli/frontier.py): registered last, listed last.
experiment_app.command("strategic-frontier")(frontier_cmd)

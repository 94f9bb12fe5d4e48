"""``deconflict plan``: ground delays for one schedule by DCB, a summary, plan.csv, Figure 4."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from deconflict.checks import POSITIVE_INT
from deconflict.cli import app
from deconflict.cli.common import (
    IMAGE_FORMATS,
    EtaModelOpt,
    FlightsOpt,
    GeneratorOpt,
    IntervalOpt,
    LevelOpt,
    MinDistanceOpt,
    MinSpacingOpt,
    RobustQuantileOpt,
    ScenarioOpt,
    SeedOpt,
    console,
    interval,
    limit_threads,
    output_path,
    print_json,
    ranged,
    scenario,
)
from deconflict.errors import InputError
from deconflict.strategic.options import MIP_GAP, SEPARATION_S, TIME_LIMIT_S, WINDOW_S

if TYPE_CHECKING:
    from deconflict.airspace.network import Network
    from deconflict.demand import Schedule

DemandOpt = Annotated[Path | None, typer.Option(help="Demand CSV to plan (default: draw one).")]
MethodOpt = Annotated[
    str,
    typer.Option(
        help="separation (Δ only), milp (optimal window DCB), heuristic (online window DCB), "
        "conflict-free (optimal, nominal trajectories kept --min-distance apart) or "
        "conflict-free-online (first come, first served)."
    ),
]
CapacityOpt = Annotated[
    int | None,
    ranged(POSITIVE_INT, "DCB capacity C: flights per window at every resource (DCB only)."),
]
ResourceCapacityOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--resource-capacity",
        help="Capacity of one resource (any waypoint on a route), NAME=C with C >= 1; "
        "repeatable; overrides --capacity there (DCB only).",
    ),
]
WindowOpt = Annotated[float, ranged(WINDOW_S, "DCB window length W (s).", "--window")]
SeparationOpt = Annotated[
    float | None,
    ranged(SEPARATION_S, "Departure separation Δ (s) (default max(⌊W/C⌋, 20)).", "--separation"),
]
EtaModeOpt = Annotated[
    str,
    typer.Option(help="Time to each resource: geometry (route / cruise) or paper (225/300/150 s)."),
]
TimeLimitOpt = Annotated[
    float | None,
    ranged(
        TIME_LIMIT_S,
        "MILP time limit (s); the best plan and its gap are shown (--method milp, or "
        "conflict-free: default 10 s).",
        "--time-limit",
    ),
]
MipGapOpt = Annotated[
    float,
    ranged(
        MIP_GAP,
        "Relative gap at which the MILP may stop (0 = prove the optimum; --method milp or "
        "conflict-free).",
    ),
]
OutOpt = Annotated[Path | None, typer.Option(help="Write the plan as CSV (one row per flight).")]
PlotOpt = Annotated[
    Path | None, typer.Option(help="Draw demand per window before/after DCB (PNG/PDF/SVG).")
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of tables.")]


def _parse_capacities(items: list[str] | None) -> dict[str, int] | None:
    """``["N_1=3", "N_2=5"]`` -> {"N_1": 3, "N_2": 5}."""
    if not items:
        return None
    out: dict[str, int] = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            cap = int(value)
        except ValueError:
            cap = None
        if not sep or not name.strip() or cap is None:
            raise InputError(
                f"--resource-capacity '{item}' must be NAME=C with C an integer, e.g. N_2=5"
            )
        out[name.strip()] = cap
    return out


def _schedule(
    net: Network,
    demand: Path | None,
    level: str | None,
    interval_s: float | None,
    generator: str,
    flights_per_route: int,
    seed: int,
) -> tuple[Schedule, str]:
    """The schedule to plan and a sentence saying where it came from."""
    import numpy as np

    from deconflict.demand import generate_schedule, load_schedule

    rng = np.random.default_rng(seed)
    if demand is not None:
        schedule = load_schedule(demand, net)
        note = f"{len(schedule)} flights from {demand}"
        if schedule.cruise_speed_mps is None:
            schedule = schedule.with_cruise_speeds(net, rng)
            note += f" (cruise speeds drawn with seed {seed})"
        return schedule, note
    lam = interval(level, interval_s)
    schedule = generate_schedule(
        net, rng, generator=generator, interval_s=lam, flights_per_route=flights_per_route
    )
    return schedule, f"{len(schedule)} flights drawn ({generator}, λ = {lam:g} s, seed {seed})"


def _summary(
    table: Any, info: dict[str, float | str], occupancy: Any, method: str, wall_s: float
) -> dict[str, Any]:
    delay = table["ground_delay_s"].to_numpy()
    out: dict[str, Any] = {
        "method": method,
        "flights": int(len(table)),
        "mean_ground_delay_s": float(delay.mean()),
        "max_ground_delay_s": float(delay.max()),
        "total_ground_delay_s": float(delay.sum()),
        "solve_time_s": float(info.get("solve_time_s", wall_s)),
    }
    keys = ("status", "gap", "lower_bound_s", "separation_s", "binaries", "heuristic_s")
    more = ("min_distance_m", "pairs_checked", "rounds", "first_come_delay_s")
    for key in (*keys, *more, "robust_quantile", "max_buffer_s"):
        if key in info:
            out[key] = info[key]
    out["resources"] = occupancy.to_dict(orient="records")
    return out


def _print(summary: dict[str, Any], note: str, capacity_note: str) -> None:
    from rich.table import Table

    console.print(f"[bold]{summary['method']}[/] plan for {note}; {capacity_note}", soft_wrap=True)
    head = Table(show_header=False)
    head.add_row("mean ground delay", f"{summary['mean_ground_delay_s']:.1f} s")
    head.add_row("max ground delay", f"{summary['max_ground_delay_s']:.1f} s")
    if "min_distance_m" in summary:
        head.add_row(
            "nominal trajectories apart by",
            f"≥ {summary['min_distance_m']:g} m ({summary['pairs_checked']:.0f} pairs checked)",
        )
        if "robust_quantile" in summary:
            head.add_row(
                "robust buffers",
                f"q = {summary['robust_quantile']:g}, up to {summary['max_buffer_s']:.1f} s",
            )
    else:
        head.add_row("departure separation Δ", f"{summary.get('separation_s', float('nan')):g} s")
    head.add_row("solve time", f"{summary['solve_time_s']:.3f} s")
    if "gap" in summary:
        milp = summary["method"] in ("milp", "conflict-free")
        label = "optimality gap" if milp else "gap to lower bound (≥ true gap)"
        status = f" ({summary['status']})" if milp else ""
        head.add_row(label, f"{100 * float(summary['gap']):.3f} %{status}")
    console.print(head)
    occ = Table(title="Window occupancy per resource (flights per window)")
    for col in (
        "resource",
        "C",
        "flights",
        "peak sched.",
        "peak plan",
        "windows",
        "full",
        "over C",
    ):
        occ.add_column(col, justify="right")
    for r in summary["resources"]:
        cap = r["capacity"]
        occ.add_row(
            r["resource"],
            "–" if cap is None else str(cap),
            str(r["flights"]),
            str(r["peak_before"]),
            str(r["peak_after"]),
            str(r["windows_used"]),
            str(r["windows_at_capacity"]),
            str(r["windows_over_capacity"]),
        )
    console.print(occ)


def _plot(table: Any, capacities: dict[str, int | None], window_s: float, path: Path) -> None:
    from deconflict.plots.dcb import dcb_figure

    dcb_figure(table, capacities, window_s).savefig(path, dpi=130)


@app.command("plan")
def plan(
    scenario_name: ScenarioOpt = "icm-paper-v1",
    demand: DemandOpt = None,
    level: LevelOpt = None,
    interval_s: IntervalOpt = None,
    generator: GeneratorOpt = "beta",
    flights_per_route: FlightsOpt = 10,
    seed: SeedOpt = 0,
    method: MethodOpt = "milp",
    capacity: CapacityOpt = None,
    resource_capacity: ResourceCapacityOpt = None,
    window_s: WindowOpt = 200.0,
    separation_s: SeparationOpt = None,
    eta_mode: EtaModeOpt = "geometry",
    time_limit_s: TimeLimitOpt = None,
    min_spacing_s: MinSpacingOpt = None,
    mip_gap: MipGapOpt = 0.0,
    min_distance_m: MinDistanceOpt = None,
    eta_model: EtaModelOpt = None,
    robust_quantile: RobustQuantileOpt = None,
    out: OutOpt = None,
    plot: PlotOpt = None,
    json_: JsonOpt = False,
) -> None:
    """Plan ground delays for one flight schedule and report delay, gap and window occupancy."""
    import time

    from deconflict.strategic import PlanError, StrategicOptions, make_planner
    from deconflict.strategic.options import check_method_options
    from deconflict.strategic.table import (
        occupancy_table,
        plan_table,
        resource_capacities,
        write_plan_csv,
    )

    limit_threads()
    net = scenario(scenario_name)
    output_path(out, "the plan")
    output_path(plot, "the figure", IMAGE_FORMATS, "--plot")
    options = StrategicOptions(
        capacity=capacity,
        window_s=window_s,
        separation_s=separation_s,
        eta_mode=eta_mode,
        time_limit_s=time_limit_s,
        resource_capacity=_parse_capacities(resource_capacity),
        mip_gap=mip_gap,
        min_spacing_s=min_spacing_s,
        min_distance_m=min_distance_m,
        eta_model=None if eta_model is None else str(eta_model),
        robust_quantile=robust_quantile,
    )
    check_method_options(method, options, "--method")
    planner = make_planner(method, options)
    schedule, note = _schedule(net, demand, level, interval_s, generator, flights_per_route, seed)
    capacities = resource_capacities(net, options)
    t0 = time.perf_counter()
    try:
        result = planner(schedule, net)
    except PlanError as exc:
        console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
        raise typer.Exit(1) from exc
    wall = time.perf_counter() - t0
    table = plan_table(schedule, net, result, options)
    occupancy = occupancy_table(table, capacities, window_s)
    summary = _summary(table, result.info, occupancy, method, wall)
    if out is not None:
        write_plan_csv(table, out)
    if plot is not None:
        _plot(table, capacities, window_s, plot)
    if json_:
        files = {"plan": str(out) if out else None, "plot": str(plot) if plot else None}
        print_json({**summary, **files})
        return
    caps = ", ".join(f"{r} C={'–' if c is None else c}" for r, c in capacities.items())
    _print(summary, note, f"W = {window_s:g} s, {caps}, ETA {eta_mode}")
    for path, what in ((out, "plan"), (plot, "figure")):
        if path is not None:
            console.print(f"{what} written to {path}")

"""``deconflict scenario``: list, show, export and build route networks; draw a city day."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from deconflict.airspace.vertiports import (
    CAPACITY,
    OFFSET_M,
    PARALLEL_DEG,
    SEPARATION_M,
    TOLERANCE_M,
    WITHIN_KM,
)
from deconflict.cli import app
from deconflict.cli.common import SeedOpt, console, output_path, print_json, ranged, scenario
from deconflict.errors import InputError

scenario_app = typer.Typer(
    help="List, inspect, export and build route networks.", no_args_is_help=True
)
app.add_typer(scenario_app, name="scenario")


@scenario_app.command("list")
def list_() -> None:
    """List the scenarios shipped with the package."""
    from deconflict.airspace import builtin_scenarios

    for name in builtin_scenarios():
        typer.echo(name)


@scenario_app.command("show")
def show(
    name: Annotated[str, typer.Argument(help="Built-in scenario name or network .toml path.")],
    plot: Annotated[
        Path | None, typer.Option(help="Also draw a map of routes and resources (PNG/PDF/SVG).")
    ] = None,
    json_: Annotated[
        bool, typer.Option("--json", help="Print the network as JSON instead of tables.")
    ] = False,
) -> None:
    """Summary tables of a network: routes, legs, resources, aircraft performance."""
    import math

    from rich.table import Table

    from deconflict.airspace import network_to_dict
    from deconflict.units import KT_TO_MPS

    net = scenario(name)
    output_path(plot, "the map")
    if json_:
        print_json(network_to_dict(net))
    else:
        console.print(f"[bold]{net.name}[/]  {net.description}", soft_wrap=True)
        routes = Table(title="Routes")
        for col in ("route", "waypoints", "legs (m)", "length (m)"):
            routes.add_column(col)
        for r in net.routes:
            routes.add_row(
                r.id,
                " → ".join(r.waypoint_ids),
                ", ".join(f"{x:.0f}" for x in r.leg_lengths_m),
                f"{r.length_m:.0f}",
            )
        console.print(routes)
        res = Table(title="Capacity-constrained resources")
        for col in ("resource", "capacity", *[f"from origin of {r.id} (m)" for r in net.routes]):
            res.add_column(col)
        offsets = net.resource_offsets_m()
        for j, rsc in enumerate(net.resources):
            res.add_row(
                rsc.id,
                "planner default" if rsc.capacity is None else str(rsc.capacity),
                *["–" if math.isnan(v) else f"{v:.0f}" for v in offsets[:, j]],
            )
        console.print(res)
        ac = net.aircraft
        console.print(
            "Aircraft: cruise "
            + "/".join(f"{v / KT_TO_MPS:g}" for v in ac.cruise_speeds_mps)
            + f" kt, speed {ac.min_speed_mps / KT_TO_MPS:g}–{ac.max_speed_mps / KT_TO_MPS:g} kt, "
            f"step Δv {ac.speed_step_mps / KT_TO_MPS:g} kt, "
            f"acceleration {ac.acceleration_mps2:g} m/s²"
        )
    if plot is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from deconflict.plots.network import plot_network

        fig, ax = plt.subplots(figsize=(7, 6))
        plot_network(net, ax)
        fig.tight_layout()
        fig.savefig(plot, dpi=130)
        plt.close(fig)
        if not json_:
            console.print(f"map written to {plot}")


@scenario_app.command("export")
def export(
    name: Annotated[str, typer.Argument(help="Built-in scenario name or network .toml path.")],
    out: Annotated[Path, typer.Option(help="Network file to write (.toml).")],
) -> None:
    """Write a network as a TOML file, to start your own network from a built-in one."""
    from deconflict.airspace import save_network

    output_path(out, "the network file")
    save_network(scenario(name), out)
    console.print(f"network written to {out}")


@scenario_app.command("build")
def build(
    vertiports: Annotated[
        Path, typer.Option(help="Vertiport CSV: name,lat,lon[,site] (lat/lon in degrees).")
    ],
    out: Annotated[Path, typer.Option(help="Network file to write (.toml).")],
    routes: Annotated[
        Path | None,
        typer.Option(
            help="Route CSV: origin,destination[,via] (via: point names separated by ';'). "
            "One of --routes, --within-km, --hub."
        ),
    ] = None,
    within_km: Annotated[
        float | None,
        ranged(
            WITHIN_KM, "Rule: both directions between every pair this close (km).", "--within-km"
        ),
    ] = None,
    hub: Annotated[
        str | None, typer.Option(help="Rule: hub and spoke, both directions to this vertiport.")
    ] = None,
    name: Annotated[str | None, typer.Option(help="Network name (default: the file stem).")] = None,
    description: Annotated[str, typer.Option(help="Free text stored in the network.")] = "",
    offset: Annotated[
        float,
        ranged(
            OFFSET_M,
            "Right-hand offset of corridors without via points, so that A->B and B->A fly "
            "apart (m); 0 = straight lines.",
            "--offset",
        ),
    ] = 0.0,
    separation: Annotated[
        float,
        ranged(
            SEPARATION_M,
            "Lateral separation required between nearly parallel corridors (m).",
            "--separation",
        ),
    ] = 500.0,
    parallel_deg: Annotated[
        float,
        ranged(
            PARALLEL_DEG,
            "Corridors closer in direction than this are nearly parallel (deg).",
            "--parallel-deg",
        ),
    ] = 10.0,
    tolerance: Annotated[
        float, ranged(TOLERANCE_M, "Points closer than this are one waypoint (m).", "--tolerance")
    ] = 50.0,
    skip_close: Annotated[
        bool,
        typer.Option(
            "--skip-close",
            help="Leave out vertiport pairs (in list order; --within-km: nearest first) whose "
            "corridors would run closer than --separation alongside ones already kept, and "
            "list them, instead of refusing the network.",
        ),
    ] = False,
    capacity: Annotated[
        int | None,
        ranged(
            CAPACITY, "Capacity of every resource found (default: the planner's).", "--capacity"
        ),
    ] = None,
) -> None:
    """Build a network from vertiports and routes: find every corridor crossing and merge,
    insert them as waypoints and resources, check lateral separation, write the TOML."""
    from deconflict.airspace.vertiports import (
        load_routes,
        load_vertiports,
        routes_hub,
        routes_within,
    )

    given = [
        o
        for o, v in (("--routes", routes), ("--within-km", within_km), ("--hub", hub))
        if v is not None
    ]
    if len(given) != 1:
        raise InputError(
            "give exactly one of --routes FILE, --within-km R or --hub NAME "
            f"(got {', '.join(given) if given else 'none'})"
        )
    output_path(out, "the network file", (".toml",))
    points = load_vertiports(vertiports)
    if routes is not None:
        specs = load_routes(routes, points)
    elif within_km is not None:
        specs = routes_within(points, within_km)
    else:
        assert hub is not None
        specs = routes_hub(points, hub)

    from deconflict.airspace.build import BuildOptions, build_network, keep_clear
    from deconflict.airspace.network_toml import network_toml

    options = BuildOptions(separation, parallel_deg, tolerance, offset, capacity)
    if skip_close:
        specs, left_out = keep_clear(points, specs, options)
        if left_out:
            pairs = sorted({" - ".join(sorted((r.origin, r.destination))) for r in left_out})
            console.print(f"left out {len(pairs)} pair(s) too close to others: {', '.join(pairs)}")
        if not specs:
            raise InputError("--skip-close left out every route: lower --separation or --offset")
    result = build_network(name or out.stem, points, specs, options, description, str(vertiports))
    out.write_text(network_toml(result.data), encoding="utf-8")
    net = result.network
    console.print(
        f"{len(net.routes)} routes, {len(net.resources)} resources ({len(result.crossings)} "
        f"crossings, {len(result.merges)} merges), {len(net.waypoints)} waypoints; "
        f"shortest leg {net.min_leg_length_m:.0f} m; written to {out}"
    )


@scenario_app.command("demand")
def demand(
    name: Annotated[str, typer.Argument(help="Built-in scenario name or network .toml path.")],
    out: Annotated[Path, typer.Option(help="Demand CSV to write.")],
    model: Annotated[
        Path | None,
        typer.Option(
            help="OD demand model (.toml: matrix and time-of-day profile); default: the one "
            "stored with the scenario (<name>.demand.toml)."
        ),
    ] = None,
    seed: SeedOpt = 0,
) -> None:
    """Draw one day of a scenario's origin-destination demand model as a demand CSV, for
    ``simulate --demand`` and ``plan --demand``."""
    from deconflict.airspace.scenarios import demand_model_path

    output_path(out, "the demand file")
    net = scenario(name)
    path = model if model is not None else demand_model_path(name)
    if path is None:
        raise InputError(
            f"scenario '{name}' has no demand model (<name>.demand.toml beside it): "
            "give one with --model"
        )
    import numpy as np

    from deconflict.demand import save_schedule
    from deconflict.demand.od import generate_od_schedule, load_od_demand, peak_airborne

    od = load_od_demand(path)
    schedule = generate_od_schedule(od, net, np.random.default_rng(seed), source=str(path))
    save_schedule(schedule, net, out)
    peak, when = peak_airborne(schedule, net)
    console.print(
        f"{len(schedule)} flights on {len({int(r) for r in schedule.route})} routes over "
        f"{od.duration_s / 3600:g} h (seed {seed}); nominal peak {peak} airborne at "
        f"t = {when:.0f} s; written to {out}"
    )

"""``deconflict scenario``: list, show and export route networks."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from deconflict.cli import app
from deconflict.cli.common import console, output_path, print_json, scenario

scenario_app = typer.Typer(help="List, inspect and export route networks.", no_args_is_help=True)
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

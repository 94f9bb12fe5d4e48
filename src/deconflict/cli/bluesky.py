"""``deconflict bluesky``: export an episode as a BlueSky scenario, fly our policies inside
BlueSky, and cross-validate the two engines on the same episodes."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from deconflict.checks import POSITIVE_INT, Range
from deconflict.cli import app
from deconflict.cli.common import (
    FlightsOpt,
    JsonOpt,
    LevelOpt,
    ScenarioOpt,
    SeedOpt,
    console,
    limit_threads,
    output_path,
    print_json,
    ranged,
)

if TYPE_CHECKING:
    from deconflict.experiments.experiment import ExperimentConfig

bluesky_app = typer.Typer(
    help="Export to, fly inside and cross-validate against the BlueSky simulator.",
    no_args_is_help=True,
)
app.add_typer(bluesky_app, name="bluesky")

BLUESKY_DT_S = Range(0, 5, lo_open=True, unit="s")
"""Allowed BlueSky time steps [s]."""
RUN_INDEX = Range(0, 10**9, unit="")
"""Allowed run numbers."""

StrategicOpt = Annotated[
    str, typer.Option(help="Strategic method: separation (Δ only), milp, heuristic.")
]
CapacityOpt = Annotated[
    int | None, ranged(POSITIVE_INT, "DCB capacity C: flights per window at each resource.")
]
ModelOpt = Annotated[
    Path | None,
    typer.Option(help="Learned policy for --tactical marl (default: the shipped marl-wide)."),
]
OriginOpt = Annotated[
    str | None,
    typer.Option(
        help="Geographic reference LAT,LON [deg] of x = 0, y = 0 for a network given in "
        "x/y metres (a lat/lon network has its own)."
    ),
]
ConflictDetectionOpt = Annotated[
    bool,
    typer.Option(
        "--conflict-detection/--no-conflict-detection",
        help="BlueSky's own conflict detection on (it only watches: resolution stays off).",
    ),
]
RunsOpt = Annotated[int, ranged(POSITIVE_INT, "Monte Carlo episodes.")]
BlueSkyDtOpt = Annotated[
    float,
    ranged(BLUESKY_DT_S, "BlueSky's time step (s); must divide the 5 s decision interval.", "--dt"),
]


def _config(
    scenario_name: str,
    level: str | None,
    flights_per_route: int,
    seed: int,
    strategic: str,
    capacity: int | None,
    tactical: str,
    model: Path | None,
    runs: int,
    on_mac: str = "remove-both",
) -> ExperimentConfig:
    from deconflict.experiments.experiment import DemandConfig, ExperimentConfig
    from deconflict.sim.config import SimConfig
    from deconflict.tactical.options import TacticalOptions

    if strategic not in ("separation", "milp", "heuristic"):
        from deconflict.errors import InputError

        raise InputError(f"--strategic {strategic}: use separation, milp or heuristic with BlueSky")
    from deconflict.strategic.options import StrategicOptions

    return ExperimentConfig(
        scenario=scenario_name,
        demand=DemandConfig(level=level or "high", flights_per_route=flights_per_route),
        strategic_method=strategic,
        strategic=StrategicOptions(capacity=capacity),
        tactical_method=tactical,
        tactical=TacticalOptions(model=model),
        sim=SimConfig(on_mac=on_mac),
        runs=runs,
        seed=seed,
    )


def _frame(cfg: ExperimentConfig, origin: str | None) -> Any:
    from deconflict.bluesky.geo import geo_frame, parse_origin

    return geo_frame(cfg.load_network(), parse_origin(origin))


@bluesky_app.command("export")
def export(
    out: Annotated[Path, typer.Option(help="The .scn file to write.")],
    scenario_name: ScenarioOpt = "icm-paper-v1",
    level: LevelOpt = None,
    flights_per_route: FlightsOpt = 10,
    seed: SeedOpt = 0,
    run: Annotated[int, ranged(RUN_INDEX, "Which run of the seed to export (0 = first).")] = 0,
    strategic: StrategicOpt = "separation",
    capacity: CapacityOpt = None,
    tactical: Annotated[
        str,
        typer.Option(
            help="none, or rule / marl: our engine flies the episode and the file carries "
            "the policy's speed advisories as time-stamped SPD commands."
        ),
    ] = "none",
    model: ModelOpt = None,
    origin: OriginOpt = None,
    conflict_detection: ConflictDetectionOpt = False,
    dt_s: Annotated[
        float | None,
        ranged(BLUESKY_DT_S, "BlueSky time step (s) set in the file (default: BlueSky's).", "--dt"),
    ] = None,
) -> None:
    """Write one episode as a BlueSky .scn file (flights, routes, speeds, deletion on arrival)."""
    limit_threads()
    output_path(out, "the scenario", (".scn",))
    from deconflict.bluesky.export import export_episode
    from deconflict.bluesky.scn import ScnSettings

    cfg = _config(
        scenario_name, level, flights_per_route, seed, strategic, capacity, tactical, model, 1
    )
    frame = _frame(cfg, origin)
    settings = ScnSettings(conflict_detection=conflict_detection, dt_s=dt_s)
    result = export_episode(cfg, frame, settings, run)
    out.write_text(result.text, encoding="utf-8")
    console.print(
        f"wrote {out}: {len(result.episode.schedule)} flights, "
        f"{len(result.advisories)} speed advisories"
    )


@bluesky_app.command("run")
def run(
    scenario_name: ScenarioOpt = "icm-paper-v1",
    level: LevelOpt = None,
    flights_per_route: FlightsOpt = 10,
    runs: RunsOpt = 5,
    seed: SeedOpt = 0,
    strategic: StrategicOpt = "separation",
    capacity: CapacityOpt = None,
    tactical: Annotated[str, typer.Option(help="Tactical method: none, rule, marl.")] = "none",
    model: ModelOpt = None,
    origin: OriginOpt = None,
    conflict_detection: ConflictDetectionOpt = False,
    dt_s: BlueSkyDtOpt = 1.0,
    on_mac: Annotated[
        str, typer.Option(help="At a MAC: remove-both, remove-follower or continue.")
    ] = "remove-both",
    json_: JsonOpt = False,
) -> None:
    """Fly Monte Carlo episodes inside BlueSky, our policy deciding from BlueSky's traffic."""
    limit_threads()
    import time

    from deconflict.bluesky.driver import BlueSkyOptions
    from deconflict.bluesky.runner import run_in_bluesky
    from deconflict.bluesky.session import Session
    from deconflict.cli.execute import _print_table
    from deconflict.metrics.basis import get_basis
    from deconflict.metrics.summary import summarize

    cfg = _config(
        scenario_name,
        level,
        flights_per_route,
        seed,
        strategic,
        capacity,
        tactical,
        model,
        runs,
        on_mac,
    )
    frame = _frame(cfg, origin)
    net = cfg.load_network()
    spec = cfg.build(net)
    session = Session()
    t0 = time.perf_counter()
    opts = BlueSkyOptions(dt_s=dt_s, conflict_detection=conflict_detection)
    result = run_in_bluesky(spec, frame, opts, session)
    summary = summarize(result.episodes, cfg.mac_model(net), get_basis(cfg.metrics.basis))
    summary["wall_time_s"] = time.perf_counter() - t0
    summary["airborne_aircraft_steps"] = float(result.airborne_steps)
    if json_:
        print_json(summary)
        return
    _print_table(
        summary,
        title=f"{net.name} in BlueSky: {runs} runs, seed {seed}, strategic {strategic}, "
        f"tactical {tactical}, step {dt_s:g} s",
    )
    console.print(
        f"{summary['wall_time_s']:.1f} s in BlueSky, "
        f"{result.airborne_steps / summary['wall_time_s']:,.0f} aircraft-steps/s"
    )


@bluesky_app.command("validate")
def validate(
    scenario_name: ScenarioOpt = "icm-paper-v1",
    level: LevelOpt = None,
    flights_per_route: FlightsOpt = 10,
    runs: RunsOpt = 5,
    seed: SeedOpt = 0,
    strategic: StrategicOpt = "separation",
    capacity: CapacityOpt = None,
    tactical: Annotated[str, typer.Option(help="Tactical method: none, rule, marl.")] = "none",
    model: ModelOpt = None,
    origin: OriginOpt = None,
    dt_s: BlueSkyDtOpt = 0.05,
    on_mac: Annotated[
        str,
        typer.Option(
            help="At a MAC, in both engines: continue (default here: a 10 m collision decided "
            "by a metre of geometry would end a flight in one engine only), remove-both or "
            "remove-follower."
        ),
    ] = "continue",
    out: Annotated[
        Path | None,
        typer.Option(help="Folder for the three tables as CSV (flights, pairs, metrics)."),
    ] = None,
    json_: JsonOpt = False,
) -> None:
    """Fly the same episodes in both engines: arrivals, pair separations, metrics side by side."""
    limit_threads()
    from deconflict.bluesky.driver import BlueSkyOptions
    from deconflict.bluesky.runner import run_in_bluesky
    from deconflict.bluesky.session import Session
    from deconflict.cli.bluesky_report import print_comparison
    from deconflict.cli.common import output_dir
    from deconflict.experiments.montecarlo import run_monte_carlo
    from deconflict.metrics.basis import get_basis
    from deconflict.metrics.summary import summarize

    if out is not None:
        output_dir(out, "the tables")
    cfg = _config(
        scenario_name,
        level,
        flights_per_route,
        seed,
        strategic,
        capacity,
        tactical,
        model,
        runs,
        on_mac,
    )
    frame = _frame(cfg, origin)
    net = cfg.load_network()
    spec = cfg.build(net)
    session = Session()
    ours = run_monte_carlo(spec)
    theirs = run_in_bluesky(spec, frame, BlueSkyOptions(dt_s=dt_s), session)
    from deconflict.bluesky.compare import compare

    basis, mac = get_basis(cfg.metrics.basis), cfg.mac_model(net)
    comparison = compare(
        ours,
        theirs,
        summarize(ours.episodes, mac, basis),
        summarize(theirs.episodes, mac, basis),
        VALIDATED_METRICS,
        cfg.sim.nmac_m,
    )
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        comparison.flights.to_csv(out / "flights.csv", index=False)
        comparison.pairs.to_csv(out / "pairs.csv", index=False)
        comparison.metrics.to_csv(out / "metrics.csv", index=False)
    if json_:
        print_json(
            {
                "max_relative_arrival_difference": comparison.max_relative_arrival_difference,
                "nmac_pairs_only_ours": len(comparison.nmac_pairs_only_ours),
                "nmac_pairs_only_bluesky": len(comparison.nmac_pairs_only_bluesky),
                "metrics": comparison.metrics.to_dict(orient="records"),
            }
        )
        return
    print_comparison(
        comparison,
        f"{net.name}: {runs} runs, seed {seed}, tactical {tactical}, BlueSky step {dt_s:g} s",
    )


VALIDATED_METRICS = (
    "flight_hours",
    "lowc_per_fh",
    "nmac_per_fh",
    "lowc_encounters_per_fh",
    "nmac_encounters_per_fh",
    "mac_est_per_100k_fh",
    "airborne_delay_s",
    "alerts_per_flight",
)
"""Metrics compared side by side by ``bluesky validate``."""

"""``deconflict simulate``: Monte Carlo episodes, a metrics table and a run directory."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from deconflict.checks import BETA, POSITIVE_INT
from deconflict.cli import app
from deconflict.cli.common import (
    SHIPPED_POLICIES_HELP,
    BasisOpt,
    DepartureErrorOpt,
    EtaModelOpt,
    GeneratedDemand,
    JsonOpt,
    MinDistanceOpt,
    MinSpacingOpt,
    OnMacOpt,
    OverwriteOpt,
    PMacOpt,
    RobustQuantileOpt,
    RunOutOpt,
    SeedOpt,
    SpeedFactorSdOpt,
    demand_options,
    limit_threads,
    ranged,
    uncertainty,
)
from deconflict.cli.execute import demand_files, execute, int_runs
from deconflict.metrics.basis import ACAS_X_RISK_RATIO, get_basis
from deconflict.sim.config import DECISION_INTERVAL_S, DT_S
from deconflict.strategic.options import SEPARATION_S, TIME_LIMIT_S, WINDOW_S
from deconflict.tactical.options import BOUNDARY_M, OBSERVATION_RANGE_M

AUTO_LOOKS_DEFAULT = 30
"""Runs per look of ``--runs auto``."""


@app.command("simulate")
@demand_options
def simulate(
    generated: GeneratedDemand,
    demand: Annotated[
        list[str] | None,
        typer.Option(
            help="Demand CSV instead of a generator. One file: every run flies it. Several "
            "(repeat --demand, or a quoted glob such as 'days/*.csv'): one run per file, in "
            "the order given (globs sorted), all in one batch."
        ),
    ] = None,
    runs: Annotated[
        str | None,
        typer.Option(
            help="Monte Carlo episodes (default 30, or one per demand file), or 'auto': "
            "batches of --auto-step runs until the TLS verdict is decided or --max-runs is "
            "reached."
        ),
    ] = None,
    max_runs: Annotated[
        int | None, ranged(POSITIVE_INT, "Cap of --runs auto (required with it, only with it).")
    ] = None,
    auto_step: Annotated[
        int, ranged(POSITIVE_INT, "Runs per look of --runs auto (only with it).")
    ] = AUTO_LOOKS_DEFAULT,
    seed: SeedOpt = 0,
    strategic: Annotated[
        str,
        typer.Option(
            help="Strategic method: separation (Δ only), milp, heuristic (window DCB), "
            "conflict-free, conflict-free-online (nominal trajectories --min-distance apart)."
        ),
    ] = "separation",
    capacity: Annotated[
        int | None,
        ranged(POSITIVE_INT, "DCB capacity C: flights per window at each resource (DCB only)."),
    ] = None,
    min_spacing_s: MinSpacingOpt = None,
    min_distance_m: MinDistanceOpt = None,
    eta_model: EtaModelOpt = None,
    robust_quantile: RobustQuantileOpt = None,
    window_s: Annotated[
        float, ranged(WINDOW_S, "DCB window length W (s) (DCB only).", "--window")
    ] = 200.0,
    separation_s: Annotated[
        float | None,
        ranged(
            SEPARATION_S,
            "Departure separation Δ (s) (default 20 s, or max(⌊W/C⌋, 20) with DCB).",
            "--separation",
        ),
    ] = None,
    eta_mode: Annotated[
        str, typer.Option(help="DCB time-to-resource estimate: geometry or paper.")
    ] = "geometry",
    time_limit_s: Annotated[
        float | None,
        ranged(
            TIME_LIMIT_S,
            "MILP time limit per plan (s) (--strategic milp, or conflict-free: default 10 s).",
            "--time-limit",
        ),
    ] = None,
    tactical: Annotated[str, typer.Option(help="Tactical method: none, rule, marl.")] = "none",
    detection: Annotated[
        str, typer.Option(help="Intruder detection: forward (Stackelberg) or all.")
    ] = "forward",
    obs_range_m: Annotated[
        float, ranged(OBSERVATION_RANGE_M, "Observation range (m).", "--obs-range")
    ] = 1500.0,
    rule_preset: Annotated[
        str | None,
        typer.Option(
            help="Rule-based preset: default (hold band 900-1100 m) or paper (one 1000 m "
            "boundary); --tactical rule only."
        ),
    ] = None,
    d_ls_m: Annotated[
        float | None,
        ranged(BOUNDARY_M, "Rule-based low-separation boundary (m); rule only.", "--d-ls"),
    ] = None,
    d_hs_m: Annotated[
        float | None,
        ranged(BOUNDARY_M, "Rule-based high-separation boundary (m); rule only.", "--d-hs"),
    ] = None,
    model: Annotated[
        Path | None,
        typer.Option(
            help="Learned policy for --tactical marl: a model file or a shipped policy "
            f"({SHIPPED_POLICIES_HELP})."
        ),
    ] = None,
    dt_s: Annotated[float, ranged(DT_S, "Integration step (s).", "--dt")] = 1.0,
    decision_interval_s: Annotated[
        float,
        ranged(
            DECISION_INTERVAL_S,
            "Decision interval (s), a whole multiple of --dt.",
            "--decision-interval",
        ),
    ] = 5.0,
    basis: BasisOpt = "default",
    on_mac: OnMacOpt = None,
    p_mac: PMacOpt = None,
    beta: Annotated[float, ranged(BETA, "ACAS X risk ratio β.")] = ACAS_X_RISK_RATIO,
    departure_error: DepartureErrorOpt = None,
    speed_factor_sd: SpeedFactorSdOpt = 0.0,
    trajectories: Annotated[
        bool, typer.Option(help="Record positions and speeds of every flight at every step.")
    ] = False,
    batch_size: Annotated[
        int, ranged(POSITIVE_INT, "Episodes simulated together (does not change results).")
    ] = 256,
    out: RunOutOpt = None,
    json_: JsonOpt = False,
    overwrite: OverwriteOpt = False,
) -> None:
    """Simulate Monte Carlo episodes; report every safety and efficiency metric (mean, 95 % CI)."""
    limit_threads()
    from deconflict.experiments.experiment import ExperimentConfig, MetricsConfig
    from deconflict.sim.config import SimConfig
    from deconflict.strategic.options import StrategicOptions
    from deconflict.tactical.options import TacticalOptions

    files = demand_files(demand or [])
    from deconflict.sim.memory import check_demand_file

    for file in files:  # before anything is read or simulated
        check_demand_file(file)
    if runs is None:
        runs = str(len(files)) if len(files) > 1 else "30"
    cfg = ExperimentConfig(
        scenario=generated.scenario,
        demand=generated.config(tuple(str(f.resolve()) for f in files)),
        strategic_method=strategic,
        strategic=StrategicOptions(
            capacity=capacity,
            window_s=window_s,
            separation_s=separation_s,
            eta_mode=eta_mode,
            time_limit_s=time_limit_s,
            min_spacing_s=min_spacing_s,
            min_distance_m=min_distance_m,
            eta_model=None if eta_model is None else str(eta_model.resolve()),
            robust_quantile=robust_quantile,
        ),
        tactical_method=tactical,
        tactical=TacticalOptions(
            detection=detection,
            observation_range_m=obs_range_m,
            preset=rule_preset,
            d_ls_m=d_ls_m,
            d_hs_m=d_hs_m,
            model=model,
        ),
        sim=SimConfig(
            dt_s=dt_s,
            decision_interval_s=decision_interval_s,
            record_trajectories=trajectories,
            on_mac=on_mac or get_basis(basis).on_mac,
        ),
        metrics=MetricsConfig(basis=basis, p_mac=p_mac, beta=beta),
        uncertainty=uncertainty(departure_error, speed_factor_sd),
        runs="auto" if runs == "auto" else int_runs(runs),
        max_runs=max_runs,
        auto_step=auto_step,
        seed=seed,
        batch_size=batch_size,
    )
    execute(cfg, out, json_, overwrite)

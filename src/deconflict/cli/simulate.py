"""``deconflict simulate``: Monte Carlo episodes, a metrics table and a run directory."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from deconflict.checks import BETA, POSITIVE_INT
from deconflict.cli import app
from deconflict.cli.common import (
    BasisOpt,
    FlightsOpt,
    GeneratorOpt,
    IntervalOpt,
    LevelOpt,
    OnMacOpt,
    PMacOpt,
    ScenarioOpt,
    SeedOpt,
    console,
    limit_threads,
    output_dir,
    print_json,
    ranged,
)
from deconflict.errors import InputError
from deconflict.metrics.basis import ACAS_X_RISK_RATIO, TLS_MAC_PER_100K_FH, MacModel, get_basis
from deconflict.sim.config import DECISION_INTERVAL_S, DT_S
from deconflict.strategic.options import SEPARATION_S, TIME_LIMIT_S, WINDOW_S
from deconflict.tactical.options import BOUNDARY_M, OBSERVATION_RANGE_M

if TYPE_CHECKING:
    from deconflict.experiments.montecarlo import BatchOutput, MonteCarloSpec

_ROWS = (
    ("flights", "flights per run", "{:.1f}"),
    ("flight_hours", "flight hours per run", "{:.3f}"),
    ("lowc_per_fh", "LoWC / fh (paper convention)", "{:.2f}"),
    ("nmac_per_fh", "NMAC / fh (paper convention)", "{:.2f}"),
    ("mac_est_per_100k_fh", "est. MAC / 100k fh", "{:.2f}"),
    ("lowc_encounters_per_fh", "LoWC encounters / fh", "{:.2f}"),
    ("nmac_encounters_per_fh", "NMAC encounters / fh", "{:.2f}"),
    ("mac_encounters_per_fh", "MAC encounters / fh", "{:.3f}"),
    ("mac_events", "simulated MACs per run", "{:.2f}"),
    ("collided_flights", "collided flights per run", "{:.2f}"),
    ("ground_delay_s", "ground delay (s per flight)", "{:.1f}"),
    ("airborne_delay_s", "airborne delay (s per flight, not collided)", "{:.1f}"),
    ("alerts_per_flight", "alerts per flight", "{:.2f}"),
    ("commands_per_flight", "speed commands issued per flight", "{:.2f}"),
)

AUTO_LOOKS_DEFAULT = 30
"""Runs per look of ``--runs auto``."""


@app.command("simulate")
def simulate(
    scenario_name: ScenarioOpt = "icm-paper-v1",
    level: LevelOpt = None,
    interval_s: IntervalOpt = None,
    generator: GeneratorOpt = "beta",
    flights_per_route: FlightsOpt = 10,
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
        str, typer.Option(help="Strategic method: separation (Δ only), milp, heuristic.")
    ] = "separation",
    capacity: Annotated[
        int | None,
        ranged(POSITIVE_INT, "DCB capacity C: flights per window at each resource (DCB only)."),
    ] = None,
    min_spacing_s: Annotated[
        float | None,
        typer.Option(
            "--min-spacing",
            help="Minimum time between consecutive planned passages at every resource (s), "
            "alongside --capacity or alone; heuristic DCB only. Range: (0, 3600] s.",
        ),
    ] = None,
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
            TIME_LIMIT_S, "MILP time limit per plan (s) (--strategic milp only).", "--time-limit"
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
            "(marl-c7, the default; marl-c7-paper; marl-c10, marl-c10-s1, marl-c10-s2)."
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
    departure_error: Annotated[
        str | None,
        typer.Option(
            help="Departure-time error added to every planned release: DIST:SD or "
            "DIST:MEAN:SD in seconds, DIST normal, uniform or lognormal (a delay), e.g. "
            "normal:15. Off by default."
        ),
    ] = None,
    speed_factor_sd: Annotated[
        float,
        typer.Option(
            help="Spread of each flight's cruise-speed factor 1 + N(0, SD) (wind, "
            "performance), e.g. 0.03. Range: 0 to 0.5. Off (0) by default."
        ),
    ] = 0.0,
    trajectories: Annotated[
        bool, typer.Option(help="Record positions and speeds of every flight at every step.")
    ] = False,
    batch_size: Annotated[
        int, ranged(POSITIVE_INT, "Episodes simulated together (does not change results).")
    ] = 256,
    out: Annotated[
        Path | None, typer.Option(help="Run directory (default runs/simulate/<UTC time>).")
    ] = None,
    json_: Annotated[
        bool, typer.Option("--json", help="Print one JSON object on stdout instead of a table.")
    ] = False,
    overwrite: Annotated[
        bool,
        typer.Option(
            help="Replace the run in --out. Without it, the same experiment resumes (or is "
            "reported complete) and a different one is refused."
        ),
    ] = False,
) -> None:
    """Simulate Monte Carlo episodes; report every safety and efficiency metric (mean, 95 % CI)."""
    limit_threads()
    from deconflict.demand.uncertainty import Uncertainty, parse_departure_error
    from deconflict.experiments.experiment import DemandConfig, ExperimentConfig, MetricsConfig
    from deconflict.sim.config import SimConfig
    from deconflict.strategic.options import StrategicOptions
    from deconflict.tactical.options import TacticalOptions

    files = demand_files(demand or [])
    if runs is None:
        runs = str(len(files)) if len(files) > 1 else "30"
    cfg = ExperimentConfig(
        scenario=scenario_name,
        demand=DemandConfig(
            level=level or "high",
            interval_s=interval_s,
            generator=generator,
            flights_per_route=flights_per_route,
            files=tuple(str(f.resolve()) for f in files),
        ),
        strategic_method=strategic,
        strategic=StrategicOptions(
            capacity=capacity,
            window_s=window_s,
            separation_s=separation_s,
            eta_mode=eta_mode,
            time_limit_s=time_limit_s,
            min_spacing_s=min_spacing_s,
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
        uncertainty=Uncertainty(*parse_departure_error(departure_error), speed_factor_sd),
        runs="auto" if runs == "auto" else _int_runs(runs),
        max_runs=max_runs,
        auto_step=auto_step,
        seed=seed,
        batch_size=batch_size,
    )
    execute(cfg, out, json_, overwrite)


def execute(cfg: Any, out: Path | None, json_: bool, overwrite: bool = False) -> None:
    """Run one :class:`~deconflict.experiments.experiment.ExperimentConfig` into a run
    directory (``experiment.toml``, ``config.json``, ``manifest.json``, the tables and
    ``summary.json``), then print the table or the JSON object (``simulate`` and ``run``)."""
    # the heavy imports, after every option has parsed (see deconflict.cli)
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    from deconflict.experiments.montecarlo import run_monte_carlo
    from deconflict.experiments.rundir import RunFolder, manifest, new_run_dir, write_json
    from deconflict.metrics.summary import summarize

    chosen = get_basis(cfg.metrics.basis)
    net = cfg.load_network()
    mac = cfg.mac_model(net)
    spec = cfg.build(net)
    looks = cfg.max_runs // cfg.auto_step if cfg.runs == "auto" else None
    if out is not None:
        output_dir(out, "the run folder")
    folder = RunFolder(new_run_dir("runs", "simulate", out), cfg.to_toml(), overwrite)
    run_dir = folder.path
    if folder.state == "complete":
        import json

        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        if json_:
            print_json({**summary, "run_dir": str(run_dir)})
            return
        console.print(
            f"{run_dir} already holds this experiment, complete: its summary follows "
            "(--overwrite runs it again)"
        )
        _print_table(summary, title=f"{net.name}: {summary['runs']:.0f} runs (kept)")
        console.print(verdict_line(summary))
        return
    files = cfg.demand.files
    config = {
        "scenario": net.name,
        "scenario_source": cfg.scenario,
        "demand": {
            "source": (
                "generator" if not files else files[0] if len(files) == 1 else "one file per run"
            ),
            "files": list(files),
            "generator": None if files else cfg.demand.generator,
            "interval_s": None if files else spec.demand.interval_s,
            "flights_per_route": None if files else cfg.demand.flights_per_route,
        },
        "strategic": {
            "method": cfg.strategic_method,
            **dataclasses.asdict(cfg.strategic),
            "resolved_separation_s": cfg.strategic.resolved_separation_s,
        },
        "tactical": {"method": cfg.tactical_method, **dataclasses.asdict(cfg.tactical)},
        "sim": dataclasses.asdict(cfg.sim),
        "uncertainty": dataclasses.asdict(cfg.uncertainty),
        "metrics": {
            "basis": chosen.name,
            "basis_description": chosen.description,
            **mac.config(),
        },
        "runs": spec.runs if looks is None else cfg.max_runs,
        "runs_auto": None if looks is None else {"max_runs": cfg.max_runs, "step": cfg.auto_step},
        "seed": cfg.seed,
        "batch_size": cfg.batch_size,
    }
    write_json(run_dir / "config.json", config)
    if folder.state == "new":
        write_json(run_dir / "manifest.json", manifest(cfg.seed))
    elif not json_:
        console.print(f"resuming {run_dir}: {folder.kept_runs()} runs kept from before")

    t0 = time.perf_counter()
    with Progress(
        TextColumn("simulating"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=console if not json_ else None,
        transient=True,
        disable=json_ or (looks is None and spec.runs <= cfg.batch_size),
    ) as progress:
        task = progress.add_task("episodes", total=spec.runs if looks is None else cfg.max_runs)

        def on_batch(batch: BatchOutput) -> None:
            folder.save(batch)
            progress.advance(task, len(batch.episodes))

        try:
            if looks is None:
                result = run_monte_carlo(spec, on_batch, folder.cached)
                summary = summarize(result.episodes, mac, chosen)
            else:
                result, summary = _sequential(
                    spec, mac, chosen, cfg.auto_step, looks, on_batch, folder.cached
                )
        except KeyboardInterrupt:
            progress.stop()
            console.print(
                f"interrupted: {folder.kept_runs()} finished runs are kept in {run_dir}; run "
                "the same command again to resume"
            )
            raise typer.Exit(130) from None
    wall = time.perf_counter() - t0
    summary["wall_time_s"] = wall
    summary["airborne_aircraft_steps"] = float(result.airborne_steps)
    folder.finish(summary)
    if json_:
        print_json({**summary, "run_dir": str(run_dir)})
        return
    capacity = cfg.strategic.capacity
    dcb = f"{cfg.strategic_method} C={capacity}" if capacity is not None else cfg.strategic_method
    _print_table(
        summary,
        title=f"{net.name}: {summary['runs']:.0f} runs, seed {cfg.seed}, strategic {dcb}, "
        f"tactical {cfg.tactical_method}, {chosen.name} basis",
    )
    if summary.get("runs_auto"):
        auto = summary["runs_auto"]
        console.print(
            f"--runs auto: {summary['runs']:.0f} runs in {auto['looks']} of at most "
            f"{auto['max_looks']} looks (each bound at α = {auto['alpha_per_look']:.2g})"
        )
    if summary["unfinished_flights"]:
        console.print(
            f"[yellow]{summary['unfinished_flights']:.0f} flights were still airborne "
            "at the time limit[/]"
        )
    console.print(f"run directory: {run_dir}  ({wall:.1f} s)")
    console.print(f"reproduce it with: deconflict run {run_dir / 'experiment.toml'}")


def _print_table(summary: dict[str, float], title: str) -> None:
    import math

    from rich.table import Table

    table = Table(title=title)
    table.add_column("metric")
    table.add_column("mean", justify="right")
    table.add_column("± 95 % CI", justify="right")
    for key, label, fmt in _ROWS:
        mean, half = summary[key], summary[f"{key}_ci95"]
        table.add_row(label, fmt.format(mean), "–" if math.isnan(half) else fmt.format(half))
    console.print(table)
    console.print(
        f"estimated MACs = P(MAC|NMAC) {summary['p_mac_given_nmac']:.4g} (measured on the "
        f"'{summary['p_mac_basis']}' basis: {summary['p_mac_source']}) × β "
        f"{summary['risk_ratio_beta']:.4g} × NMACs counted on the '{summary['nmac_count_basis']}'"
        " basis"
    )
    console.print(verdict_line(summary))


def verdict_line(summary: dict[str, Any]) -> str:
    """The TLS verdict in words, with its bounds and (if undecided) the runs that would decide."""
    verdict = summary["tls_verdict"]
    colour = {"meets": "green", "fails": "red"}.get(verdict, "yellow")
    text = (
        f"TLS {TLS_MAC_PER_100K_FH:g}: [bold {colour}]{verdict}[/] — pooled "
        f"{summary['mac_est_pooled_per_100k_fh']:.3g}, one-sided 95 % bounds "
        f"[{summary['mac_est_lower95_per_100k_fh']:.3g}, "
        f"{summary['mac_est_upper95_per_100k_fh']:.3g}] est. MAC / 100k fh from "
        f"{summary['tls_nmac_count']:.0f} NMAC counts"
    )
    if verdict == "undecided" and summary.get("tls_runs_needed") is not None:
        text += f"; about {summary['tls_runs_needed']:,} runs would decide it at this rate"
    return text


def demand_files(items: list[str]) -> list[Path]:
    """The demand files of ``--demand``: paths as given, and glob patterns expanded (sorted).

    Raises:
        InputError: a pattern matches no file, or a file is named twice.
    """
    import glob

    files: list[Path] = []
    for item in items:
        if any(c in item for c in "*?[") and not Path(item).exists():
            matches = sorted(glob.glob(item))
            if not matches:
                raise InputError(f"--demand '{item}': no file matches this pattern")
            files.extend(Path(m) for m in matches)
        else:
            files.append(Path(item))
    seen: set[Path] = set()
    for f in files:
        key = f.resolve()
        if key in seen:
            raise InputError(f"--demand '{f}' is given twice: each file is one run")
        seen.add(key)
    return files


def _int_runs(runs: str) -> int:
    """``--runs`` as a number (``auto`` is handled by the caller)."""
    try:
        return int(runs)
    except ValueError:
        raise InputError(f"--runs '{runs}': give a number of runs or 'auto'") from None


def _sequential(
    spec: MonteCarloSpec,
    mac: MacModel,
    basis: Any,
    step: int,
    looks: int,
    on_batch: Any,
    cache: Any = None,
) -> tuple[Any, dict[str, Any]]:
    """Sequential Monte Carlo: ``step`` runs at a time until the verdict is decided.

    Each look tests at α = 0.05 / ``looks`` per side (Bonferroni over the looks that the cap
    allows), so the verdict, once decided, is wrong with probability at most 5 % however many
    looks it took.
    """
    import pandas as pd

    from deconflict.experiments.montecarlo import run_monte_carlo
    from deconflict.metrics.summary import summarize

    alpha = 0.05 / looks
    parts: list[Any] = []
    steps = 0
    for look in range(looks):
        chunk = dataclasses.replace(spec, runs=step, first_run=look * step)
        result = run_monte_carlo(chunk, on_batch, cache)
        parts.append(result.episodes)
        steps += result.airborne_steps
        summary = summarize(pd.concat(parts, ignore_index=True), mac, basis, alpha=alpha)
        if summary["tls_verdict"] != "undecided":
            break
    result.episodes = pd.concat(parts, ignore_index=True)
    result.airborne_steps = steps
    summary["runs_auto"] = {"looks": look + 1, "max_looks": looks, "alpha_per_look": alpha}
    return result, summary

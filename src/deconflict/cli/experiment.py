"""``deconflict experiment``: the paper's studies on the parallel, resumable grid runner."""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from deconflict.checks import POSITIVE_INT, SEED, Range
from deconflict.cli import app
from deconflict.cli.common import BasisOpt, OnMacOpt, console, limit_threads, output_dir, ranged
from deconflict.errors import InputError
from deconflict.experiments.paper import LEVELS
from deconflict.metrics.basis import (
    ACAS_X_RISK_RATIO,
    PAPER_P_MAC_GIVEN_NMAC,
    Basis,
    MacModel,
    get_basis,
)

if TYPE_CHECKING:
    import pandas as pd

    from deconflict.experiments.runner import TaskResult
    from deconflict.experiments.studies import StudyContext

# Studies, tables and figures are imported inside the commands, after the options have parsed,
# so that --help and argument errors stay fast (see deconflict.cli).

experiment_app = typer.Typer(
    help="The paper's studies: P(MAC|NMAC), capacity sweep, comparison, speed curves.",
    no_args_is_help=True,
)
app.add_typer(experiment_app, name="experiment")

RunsOpt = Annotated[int, ranged(POSITIVE_INT, "Monte Carlo runs per configuration.")]
SeedOpt = Annotated[
    int,
    ranged(
        SEED,
        "Root seed: run k of every configuration uses child "
        "k of it (the same demand across methods).",
    ),
]
WorkersOpt = Annotated[int | None, ranged(POSITIVE_INT, "Parallel workers (default: CPU cores).")]
BackendOpt = Annotated[str, typer.Option(help="Where tasks run: local (process pool) or ray.")]
AddressOpt = Annotated[
    str | None,
    typer.Option(help="Ray cluster to join (host:port or auto); default: start a local one."),
]
ChunkOpt = Annotated[
    int, ranged(POSITIVE_INT, "Runs simulated together per task (the unit of resume).")
]
PMacOpt = Annotated[
    str | None,
    typer.Option(
        "--p-mac",
        help="P(MAC|NMAC): default the value stored with the scenario (paper basis: 5.038e-3); "
        "'estimate' (measure it from unmitigated runs into this folder), 'paper', a number "
        "(VALUE or VALUE:BASIS), or a pmac.json.",
    ),
]
PMacRunsOpt = Annotated[
    int, ranged(POSITIVE_INT, "Unmitigated runs for --p-mac estimate (only with it).")
]
ModelOpt = Annotated[
    Path | None,
    typer.Option(
        help="Learned policy for MARL: a model file or a shipped policy "
        "(marl-c7, the default; marl-c7-paper; marl-c10, marl-c10-s1, marl-c10-s2)."
    ),
]
DetectionOpt = Annotated[str, typer.Option(help="Intruder detection: forward or all.")]


def out_dir(out: Path | None, study: str) -> Path:
    """The study folder: ``--out`` or ``runs/<study>`` (fixed, so re-running resumes)."""
    path = output_dir(out if out is not None else Path("runs") / study, "the study folder")
    path.mkdir(parents=True, exist_ok=True)
    return path


def default_workers(workers: int | None) -> int:
    """``--workers``, or the number of CPU cores."""
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise InputError(f"--workers must be >= 1 (got {n})")
    return n


@contextlib.contextmanager
def study_context(
    folder: Path,
    seed: int,
    workers: int | None,
    backend: str,
    address: str | None,
    chunk: int,
    quiet: bool = False,
) -> Iterator[StudyContext]:
    """A context over ``folder/episodes.csv`` with a progress bar (call :func:`report_failures`
    once the results are saved)."""
    limit_threads()
    if chunk < 1:
        raise InputError(f"--chunk must be >= 1 (got {chunk})")
    if address is not None and backend != "ray":
        raise InputError(f"--address is for --backend ray (the backend is {backend})")
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from deconflict.experiments.runner import EpisodeStore, make_backend
    from deconflict.experiments.studies import StudyContext

    runner = make_backend(backend, default_workers(workers), address)
    progress = Progress(
        TextColumn("{task.description:<22}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=False,
        disable=quiet,
    )

    def hook(what: str, runs: int) -> Callable[[TaskResult], None]:
        task = progress.add_task(what, total=runs)

        def on_result(result: TaskResult) -> None:
            progress.advance(task, result.task.runs)
            if result.error is not None:
                first = result.error.strip().splitlines()[0]
                progress.console.print(f"[red]failed:[/] {result.task.name}: {first}")

        return on_result

    ctx = StudyContext(EpisodeStore(folder / "episodes.csv"), runner, seed, chunk, hook)
    try:
        with progress:
            yield ctx
    finally:
        runner.close()


def report_failures(ctx: StudyContext, folder: Path) -> None:
    """Write ``failures.json``; exit 1 naming every failed configuration and seed."""
    from deconflict.experiments.rundir import write_json

    path = folder / "failures.json"
    if not ctx.failures:
        path.unlink(missing_ok=True)
        return
    write_json(
        path,
        [
            {
                "task": f.task.name,
                "config": f.task.config.key,
                "root_seed": f.task.seed,
                "first_run": f.task.first_run,
                "runs": f.task.runs,
                "error": f.error,
            }
            for f in ctx.failures
        ],
    )
    console.print(
        f"[bold red]{len(ctx.failures)} task(s) failed[/] (details in {path}); "
        "every other result is kept — run the same command again to retry them:"
    )
    for f in ctx.failures:
        first = (f.error or "").strip().splitlines()[0] if f.error else "?"
        console.print(f"  {f.task.name}: {first}")
    raise typer.Exit(1)


def resolve_p_mac(
    value: str | None, ctx: StudyContext, runs: int, basis: Basis, folder: Path
) -> MacModel:
    """The MAC model of ``--p-mac`` on ``basis`` (``estimate`` runs ``pmac`` into ``folder``)."""
    from deconflict.airspace import load_scenario
    from deconflict.cli.common import mac_model
    from deconflict.experiments.rundir import write_json
    from deconflict.experiments.studies import run_pmac

    if value == "estimate":
        est = run_pmac(ctx, runs, on_mac=basis.on_mac)
        write_json(folder / "pmac.json", est)
        value = str(folder / "pmac.json")
    network = load_scenario("icm-paper-v1")
    return mac_model(value, basis.name, "icm-paper-v1", network, ACAS_X_RISK_RATIO)


def check_pmac_runs(p_mac: str | None, pmac_runs: int) -> None:
    """``--pmac-runs`` is used by ``--p-mac estimate`` only."""
    if pmac_runs != 200 and p_mac != "estimate":
        raise InputError(
            f"--pmac-runs {pmac_runs} only applies to --p-mac estimate: add --p-mac estimate "
            "or leave --pmac-runs out"
        )


def check_runs(runs: int, what: str = "--runs") -> int:
    """Runs per configuration must be positive."""
    if runs < 1:
        raise InputError(f"{what} must be >= 1 (got {runs})")
    return runs


def model_arg(model: Path | None, detection: str | None = None) -> str | None:
    """A model file read and checked here (readable, our features, ``detection`` if given),
    so a bad file fails before any work starts rather than in every MARL task."""
    if model is None:
        return None
    from deconflict.rl.inference import resolve_model
    from deconflict.rl.model import load_model

    model = resolve_model(model)
    if not model.is_file():
        raise InputError(f"model file '{model}' does not exist")
    _, spec, _ = load_model(model)
    if detection is not None and spec.detection != detection:
        raise InputError(
            f"model was trained with --detection {spec.detection}, the study asks for "
            f"--detection {detection}: pass --detection {spec.detection}",
            source=str(model),
        )
    return str(model.resolve())


def save_meta(folder: Path, study: str, params: dict[str, Any], seed: int) -> None:
    """``<study>.config.json`` and ``manifest.json`` of a study folder."""
    from deconflict.experiments.rundir import manifest, write_json

    write_json(folder / f"{study}.config.json", params)
    write_json(folder / "manifest.json", manifest(seed))


def run_study(
    study: Any,
    folder: Path,
    name: str,
    params: dict[str, Any],
    runs: int,
    seed: int,
    p_mac: str | None,
    pmac_runs: int,
    detection: str,
    model_path: str | None,
    basis: Basis,
    on_mac: str | None,
    grid: tuple[int | None, str, str | None, int],
) -> tuple[StudyContext, dict[str, Any]]:
    """Record the study's options, resolve P(MAC|NMAC) and run it into ``folder``."""
    from deconflict.experiments.rundir import write_json

    meta = {
        **params,
        "runs": runs,
        "seed": seed,
        "p_mac": p_mac,
        "detection": detection,
        "model": model_path,
        "basis": basis.name,
        "on_mac": on_mac or basis.on_mac,
    }
    save_meta(folder, name, meta, seed)
    workers, backend, address, chunk = grid
    with study_context(folder, seed, workers, backend, address, chunk) as ctx:
        mac = resolve_p_mac(p_mac, ctx, pmac_runs, basis, folder)
        write_json(folder / "p_mac.json", mac.config())
        result = study.run(ctx, mac, folder)
    return ctx, result


# --------------------------------------------------------------------------- commands


@experiment_app.command("pmac")
def pmac_cmd(
    runs: RunsOpt = 200,
    level: Annotated[str, typer.Option(help="Demand level of the unmitigated runs.")] = "high",
    seed: SeedOpt = 0,
    workers: WorkersOpt = None,
    backend: BackendOpt = "local",
    address: AddressOpt = None,
    chunk: ChunkOpt = 50,
    scenario_name: Annotated[
        str, typer.Option("--scenario", help="Built-in scenario name or network .toml.")
    ] = "icm-paper-v1",
    on_mac: Annotated[
        str, typer.Option("--on-mac", help="At a MAC: remove-both, remove-follower, continue.")
    ] = "remove-both",
    out: Annotated[Path | None, typer.Option(help="Study folder (default runs/pmac).")] = None,
) -> None:
    """Estimate P(MAC|NMAC) from unmitigated traffic on every basis: MACs ÷ NMAC counts per
    encounter, per decision interval, per 1 s sample and per decision-instant sample, each
    with a bootstrap 95 % CI. Pass the pmac.json it writes to --p-mac."""
    check_runs(runs)
    from deconflict.experiments.study import PmacStudy

    folder = out_dir(out, "pmac")
    params = {
        "runs": runs,
        "level": level,
        "seed": seed,
        "scenario": scenario_name,
        "on_mac": on_mac,
    }
    save_meta(folder, "pmac", params, seed)
    with study_context(folder, seed, workers, backend, address, chunk) as ctx:
        est = PmacStudy(runs, level, on_mac, scenario_name).run(ctx, MacModel(), folder)["pmac"]
    _print_pmac(est)
    console.print(f"results: {folder / 'pmac.json'}")
    report_failures(ctx, folder)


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
def sweep_cmd(
    capacities: Annotated[str, typer.Option(help="Capacities: a range 1-11, a list, or both.")] = (
        "1-11"
    ),
    tactical: Annotated[str, typer.Option(help="Tactical methods, comma-separated.")] = (
        "none,rule,marl"
    ),
    runs: RunsOpt = 30,
    level: Annotated[str, typer.Option(help="Demand level.")] = "high",
    seed: SeedOpt = 0,
    workers: WorkersOpt = None,
    backend: BackendOpt = "local",
    address: AddressOpt = None,
    chunk: ChunkOpt = 10,
    p_mac: PMacOpt = None,
    pmac_runs: PMacRunsOpt = 200,
    detection: DetectionOpt = "forward",
    model: ModelOpt = None,
    basis: BasisOpt = "default",
    on_mac: OnMacOpt = None,
    out: Annotated[
        Path | None, typer.Option(help="Study folder (default runs/capacity-sweep).")
    ] = None,
) -> None:
    """Estimated MACs against DCB capacity per tactical method, TLS verdicts with confidence,
    the largest capacity that meets the TLS."""
    from deconflict.experiments.studies import parse_capacities, parse_names
    from deconflict.experiments.study import SweepStudy
    from deconflict.methods import TACTICAL_METHODS

    chosen = get_basis(basis)
    caps = parse_capacities(capacities)
    methods = parse_names(tactical, sorted(TACTICAL_METHODS), "tactical method")
    check_runs(runs)
    check_pmac_runs(p_mac, pmac_runs)
    model_path = model_arg(model, detection)
    folder = out_dir(out, "capacity-sweep")
    params = {"capacities": caps, "tactical": methods, "level": level}
    study = SweepStudy(
        tuple(caps), tuple(methods), runs, level, detection, model_path, chosen, on_mac
    )
    ctx, result = run_study(
        study,
        folder,
        "capacity-sweep",
        params,
        runs,
        seed,
        p_mac,
        pmac_runs,
        detection,
        model_path,
        chosen,
        on_mac,
        (workers, backend, address, chunk),
    )
    if "table" not in result:
        report_failures(ctx, folder)
        return
    table, tls = result["table"], result["tls"]
    _print_sweep(table, tls)
    console.print(f"results: {folder}/capacity_sweep.csv, tls.csv, capacity_sweep.png")
    report_failures(ctx, folder)


def _print_sweep(table: pd.DataFrame, tls: pd.DataFrame) -> None:
    import pandas as pd
    from rich.table import Table

    from deconflict.experiments.report import fmt

    view = Table(title="estimated MACs / 100,000 fh (mean ± 95 % CI, TLS verdict; paper)")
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
            paper = r["paper_mac_est_per_100k_fh"]
            cells.append(
                fmt(r["mac_est_per_100k_fh"], r["mac_est_per_100k_fh_ci95"])
                + f" {r['tls_verdict']}"
                + ("" if paper is None or pd.isna(paper) else f" ({paper:g})")
            )
        view.add_row(str(cap), *cells)
    console.print(view)
    for _, r in tls.iterrows():
        largest = r["largest_capacity_meeting_tls"]
        paper = r["paper_largest_capacity"]
        console.print(
            f"{r['tactical']}: largest C meeting the TLS "
            f"{'none' if largest is None or pd.isna(largest) else int(largest)}"
            f" (paper: {'none' if paper is None or pd.isna(paper) else int(paper)})"
        )


@experiment_app.command("comparison")
def comparison_cmd(
    runs: RunsOpt = 30,
    levels: Annotated[str, typer.Option(help="Demand levels, comma-separated.")] = (
        "high,medium,low"
    ),
    seed: SeedOpt = 0,
    workers: WorkersOpt = None,
    backend: BackendOpt = "local",
    address: AddressOpt = None,
    chunk: ChunkOpt = 10,
    p_mac: PMacOpt = None,
    pmac_runs: PMacRunsOpt = 200,
    detection: DetectionOpt = "forward",
    model: ModelOpt = None,
    basis: BasisOpt = "default",
    on_mac: OnMacOpt = None,
    out: Annotated[Path | None, typer.Option(help="Study folder (default runs/comparison).")] = (
        None
    ),
) -> None:
    """The paper's six-method table (no intervention, rule, MARL, DCB C=1, rule+DCB C=4,
    MARL+DCB C=7) at each demand level, every metric with its 95 % CI beside the paper's."""
    from deconflict.experiments.studies import parse_names
    from deconflict.experiments.study import ComparisonStudy

    chosen = get_basis(basis)
    lv = parse_names(levels, LEVELS, "demand level")
    check_runs(runs)
    check_pmac_runs(p_mac, pmac_runs)
    model_path = model_arg(model, detection)
    folder = out_dir(out, "comparison")
    study = ComparisonStudy(runs, tuple(lv), detection, model_path, chosen, on_mac)
    ctx, result = run_study(
        study,
        folder,
        "comparison",
        {"levels": lv},
        runs,
        seed,
        p_mac,
        pmac_runs,
        detection,
        model_path,
        chosen,
        on_mac,
        (workers, backend, address, chunk),
    )
    if "table" not in result:
        report_failures(ctx, folder)
        return
    table = result["table"]
    _print_comparison(table, lv)
    console.print(f"results: {folder}/comparison.csv, comparison_summary.csv, comparison.png")
    report_failures(ctx, folder)


def _print_comparison(table: pd.DataFrame, levels: list[str]) -> None:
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
        view = Table(title=f"{level} demand: ours ± 95 % CI (paper)")
        view.add_column("method")
        for _, label, _ in metrics:
            view.add_column(label, justify="right")
        rows = table[table["level"] == level]
        for method in dict.fromkeys(rows["method"]):
            cells = []
            for metric, _, digits in metrics:
                r = rows[(rows["method"] == method) & (rows["metric"] == metric)].iloc[0]
                paper = r["paper"]
                cells.append(
                    fmt(r["ours"], r["ci95"], digits)
                    + ("" if paper is None or pd.isna(paper) else f" ({paper:g})")
                )
            view.add_row(str(method), *cells)
        console.print(view)


@experiment_app.command("speed-curves")
def speed_cmd(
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
) -> None:
    """Speed against time of 8 aircraft, rule-based (ours and the authors' preset) vs MARL."""
    limit_threads()
    if run < 0:
        raise InputError(f"--run must be >= 0 (got {run})")
    from deconflict.experiments.speed import run_speed_curves

    folder = out_dir(out, "speed-curves")
    t0 = time.perf_counter()
    path = run_speed_curves(
        folder, seed, run, level, aircraft, detection, model_arg(model, detection)
    )
    console.print(
        f"speed curves written to {path} ({time.perf_counter() - t0:.1f} s); "
        f"recordings in {folder}/rule, rule-paper, marl (replayable)"
    )

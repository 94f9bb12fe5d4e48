"""``deconflict reproduce``: every study of the paper, then ``report.md`` with its figures."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Annotated

import typer

from deconflict.checks import POSITIVE_INT
from deconflict.cli import app
from deconflict.cli.common import (
    DepartureErrorOpt,
    OverwriteOpt,
    SpeedFactorSdOpt,
    console,
    ranged,
    uncertainty,
)
from deconflict.cli.grid import (
    AddressOpt,
    BackendOpt,
    ChunkOpt,
    DetectionOpt,
    ModelOpt,
    SeedOpt,
    WorkersOpt,
    check_runs,
    model_arg,
    open_study,
    out_dir,
    report_failures,
    study_context,
)
from deconflict.errors import InputError


@app.command("reproduce")
def reproduce(
    ctx: typer.Context,
    out: Annotated[Path, typer.Option(help="Report folder (re-running it resumes).")] = Path(
        "report"
    ),
    quick: Annotated[
        bool, typer.Option(help="Same pipeline with 4 runs per configuration (< 2 min).")
    ] = False,
    runs: Annotated[
        int | None,
        ranged(POSITIVE_INT, "Runs per configuration (default 30, or 4 with --quick)."),
    ] = None,
    seed: SeedOpt = 0,
    workers: WorkersOpt = None,
    backend: BackendOpt = "local",
    address: AddressOpt = None,
    chunk: ChunkOpt = 10,
    detection: DetectionOpt = "forward",
    model: ModelOpt = None,
    training_runs: Annotated[
        list[Path] | None,
        typer.Option(
            "--training-run",
            help="Training run folder whose learning curve to add (repeat for several).",
        ),
    ] = None,
    report_only: Annotated[
        bool, typer.Option(help="Rebuild report.md from the saved results without simulating.")
    ] = False,
    basis: Annotated[
        str,
        typer.Option(
            help="Bases of the sweep and the comparison: both (default and paper, beside each "
            "other) or default (skips the paper basis). Each basis has its own on-MAC rule; "
            "for another, use the experiment commands' --on-mac."
        ),
    ] = "both",
    p_mac: Annotated[
        str | None,
        typer.Option(
            "--p-mac",
            help="P(MAC|NMAC) of the default basis instead of the one measured by the "
            "reproduction: a number (on the default basis' count; VALUE:BASIS to name it) or "
            "a pmac.json from 'experiment pmac'. The paper basis keeps 5.038e-3.",
        ),
    ] = None,
    city: Annotated[
        bool,
        typer.Option(
            help="Add the city study: none, rule and MARL at C = 4, 7, 11 on dfw-city-v1 "
            "(heuristic DCB, a day of its OD model per run; about 4 min on 2 cores)."
        ),
    ] = False,
    overwrite: OverwriteOpt = False,
    departure_error: DepartureErrorOpt = None,
    speed_factor_sd: SpeedFactorSdOpt = 0.0,
) -> None:
    """P(MAC|NMAC), the capacity sweep, the six-method comparison, an ETA sensitivity study,
    speed curves, DCB and learning-curve figures, and report.md comparing all with the paper."""
    from deconflict.experiments.report import build_report
    from deconflict.experiments.reproduce import ReproduceSpec, run_reproduction

    bases = {"both": ("default", "paper"), "default": ("default",)}.get(basis)
    if bases is None:
        raise InputError(f"--basis '{basis}': use both or default")
    if p_mac is not None:  # checked before any work starts
        from deconflict.metrics.basis import BASES, parse_p_mac

        parse_p_mac(p_mac, BASES["default"], "icm-paper-v1")
    noise = uncertainty(departure_error, speed_factor_sd)
    if report_only:
        console.print(f"report written to {build_report(out_dir(out, 'report'))}")
        return
    logs = {}
    for run in training_runs or []:
        if not (run / "log.csv").is_file():
            raise InputError("not a training run (no log.csv)", source=str(run))
        logs[run.name] = run / "log.csv"
    spec = ReproduceSpec.quick_spec() if quick else ReproduceSpec()
    if runs is not None:
        check_runs(runs)
        spec = dataclasses.replace(spec, runs=runs)
    checked = model_arg(model, detection)
    spec = dataclasses.replace(
        spec,
        detection=detection,
        model=checked,
        bases=bases,
        p_mac=p_mac,
        uncertainty=noise,
        city=city,
    )
    params = {
        **dataclasses.asdict(spec),
        "seed": seed,
        "training_runs": [str(p.resolve()) for p in logs.values()],
    }
    if not city:  # folders made before the city study keep resuming
        del params["city"], params["city_capacities"]
    folder = open_study(out, "reproduce", params, overwrite, ctx)
    t0 = time.perf_counter()
    with study_context(folder, seed, workers, backend, address, chunk) as grid:
        run_reproduction(grid, spec, folder.path, logs)
    path = build_report(folder.path)
    console.print(f"report written to {path} ({time.perf_counter() - t0:.0f} s)")
    report_failures(grid, folder.path)

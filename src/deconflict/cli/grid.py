"""What the grid commands share (``experiment`` and ``reproduce``): their options, the study
context with its progress bar, failure reports, and the P(MAC|NMAC) and model checks."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from deconflict.checks import POSITIVE_INT, SEED
from deconflict.cli.common import (
    SHIPPED_POLICIES_HELP,
    console,
    limit_threads,
    output_dir,
    ranged,
)
from deconflict.errors import InputError
from deconflict.experiments.paper import PAPER_SCENARIO
from deconflict.metrics.basis import Basis, MacModel

if TYPE_CHECKING:
    from deconflict.demand.uncertainty import Uncertainty
    from deconflict.experiments.rundir import StudyFolder
    from deconflict.experiments.runner import TaskResult
    from deconflict.experiments.studies import StudyContext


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
        help=f"Learned policy for MARL: a model file or a shipped policy ({SHIPPED_POLICIES_HELP})."
    ),
]
DetectionOpt = Annotated[str, typer.Option(help="Intruder detection: forward or all.")]


def parse_capacities(text: str) -> list[int]:
    """``1-11``, ``2,4,7`` or a mix (``1-3,7``) → sorted capacities, each >= 1."""
    values: set[int] = set()
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise InputError(
                f"capacity range '{text}': '{part}' is not a number or a range like 1-11"
            ) from None
        if b < a:
            raise InputError(f"capacity range '{part}' is empty: write it low-high, e.g. {b}-{a}")
        if a < 1:
            raise InputError(f"capacity range '{part}': capacities must be >= 1")
        values.update(range(a, b + 1))
    if not values:
        raise InputError(f"capacity range '{text}' names no capacity")
    return sorted(values)


def parse_names(text: str, known: Sequence[str], what: str) -> list[str]:
    """Comma-separated names, each one of ``known``, in the given order, without repeats."""
    names = list(dict.fromkeys(p.strip() for p in text.split(",") if p.strip()))
    if not names:
        raise InputError(f"no {what} given")
    for name in names:
        if name not in known:
            raise InputError(f"unknown {what} '{name}': use one of {', '.join(known)}")
    return names


def out_dir(out: Path | None, study: str) -> Path:
    """The study folder: ``--out`` or ``runs/<study>`` (fixed, so re-running resumes)."""
    path = output_dir(out if out is not None else Path("runs") / study, "the study folder")
    path.mkdir(parents=True, exist_ok=True)
    return path


def open_study(
    out: Path | None,
    study: str,
    params: dict[str, Any],
    overwrite: bool = False,
    command: typer.Context | None = None,
) -> StudyFolder:
    """The study's run folder (``--out`` or ``runs/<study>``), opened for ``params``: new,
    resumed (the same options), or refused (other options, or not a folder of this study).
    ``command``'s options are written to ``study.toml``, which ``deconflict run`` replays."""
    from deconflict.cli.command_file import write_command_file
    from deconflict.experiments.rundir import StudyFolder

    path = output_dir(out if out is not None else Path("runs") / study, "the study folder")
    folder = StudyFolder(path, study, params, overwrite)
    if command is not None:
        write_command_file(folder.path, command)
    return folder


def default_workers(workers: int | None) -> int:
    """``--workers``, or the number of CPU cores."""
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise InputError(f"--workers must be >= 1 (got {n})")
    return n


@contextlib.contextmanager
def study_context(
    folder: StudyFolder,
    seed: int,
    workers: int | None,
    backend: str,
    address: str | None,
    chunk: int,
    quiet: bool = False,
) -> Iterator[StudyContext]:
    """A context over ``folder/episodes.csv`` with a progress bar (call :func:`report_failures`
    once the results are saved). Ctrl-C prints the runs kept and the command that resumes."""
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

    ctx = StudyContext(EpisodeStore(folder.path / "episodes.csv"), runner, seed, chunk, hook)
    try:
        with progress:
            yield ctx
    except KeyboardInterrupt:
        runner.close()
        console.print(folder.interrupted(f"{folder.kept_runs()} finished runs"))
        raise typer.Exit(130) from None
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
    value: str | None,
    ctx: StudyContext,
    runs: int,
    basis: Basis,
    folder: Path,
    uncertainty: Uncertainty | None = None,
    scenario: str = PAPER_SCENARIO,
) -> MacModel:
    """The MAC model of ``--p-mac`` on ``basis`` for ``scenario`` (its stored P values, or
    ``estimate``: ``pmac`` run on it into ``folder``, under the study's ``uncertainty``)."""
    from deconflict.experiments.experiment import ExperimentConfig, MetricsConfig
    from deconflict.experiments.rundir import write_json
    from deconflict.experiments.studies import run_pmac

    if value == "estimate":
        est = run_pmac(ctx, runs, on_mac=basis.on_mac, scenario=scenario, uncertainty=uncertainty)
        write_json(folder / "pmac.json", est)
        value = str(folder / "pmac.json")
    cfg = ExperimentConfig(scenario=scenario, metrics=MetricsConfig(basis=basis.name, p_mac=value))
    return cfg.mac_model(cfg.load_network())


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


def uncertainty_meta(uncertainty: Uncertainty) -> dict[str, Any]:
    """How a study records its uncertainty: every field, and the label its tables print."""
    import dataclasses

    return {**dataclasses.asdict(uncertainty), "label": uncertainty.label()}

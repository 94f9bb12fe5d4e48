"""Running one experiment configuration into a run folder and printing its summary: what
``simulate`` and ``run`` share."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from deconflict.cli.common import console, output_dir, print_json
from deconflict.errors import InputError
from deconflict.metrics.basis import TLS_MAC_PER_100K_FH, MacModel, get_basis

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
    if cfg.strategic.eta_model is not None:  # the robust plan's model, saved with the run
        import shutil

        shutil.copyfile(cfg.strategic.eta_model, run_dir / "eta-model.json")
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
                result = run_monte_carlo(spec, on_batch, folder.cached, keep_tables=False)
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


def int_runs(runs: str) -> int:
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
        result = run_monte_carlo(chunk, on_batch, cache, keep_tables=False)
        parts.append(result.episodes)
        steps += result.airborne_steps
        summary = summarize(pd.concat(parts, ignore_index=True), mac, basis, alpha=alpha)
        if summary["tls_verdict"] != "undecided":
            break
    result.episodes = pd.concat(parts, ignore_index=True)
    result.airborne_steps = steps
    summary["runs_auto"] = {"looks": look + 1, "max_looks": looks, "alpha_per_look": alpha}
    return result, summary

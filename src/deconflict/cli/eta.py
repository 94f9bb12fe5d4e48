"""``deconflict eta-model``: learn an ETA-uncertainty model from simulated episodes, save it as
JSON with its provenance and plot it (the buffers of robust conflict-free plans)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from deconflict.checks import POSITIVE_INT, SEED, Range
from deconflict.cli import app
from deconflict.cli.common import (
    IMAGE_FORMATS,
    DepartureErrorOpt,
    GeneratedDemand,
    MinDistanceOpt,
    SpeedFactorSdOpt,
    console,
    demand_options,
    limit_threads,
    output_path,
    ranged,
    uncertainty,
)
from deconflict.strategic.options import ROBUST_QUANTILE

if TYPE_CHECKING:
    from deconflict.strategic.eta_model import EtaModel

BIN_S = Range(0, 3600, lo_open=True, unit="s")
"""Allowed width of a τ bin of the model [s]."""
LEARN_SEED = 1_000_000
"""Default root seed of the learning episodes: far from the seeds that runs are evaluated
with (0 by default), so that a model is never scored on the episodes it was learnt from."""


@app.command("eta-model")
@demand_options
def eta_model(
    generated: GeneratedDemand,
    strategic: Annotated[
        str,
        typer.Option(help="Strategic method of the learning episodes' plans (as in simulate)."),
    ] = "conflict-free-online",
    min_distance_m: MinDistanceOpt = None,
    plan_eta_model: Annotated[
        Path | None,
        typer.Option(
            "--plan-eta-model",
            help="Plan the learning episodes robustly with this earlier model (to iterate "
            "a model towards the robust plan that uses it; conflict-free methods only).",
        ),
    ] = None,
    robust_quantile: Annotated[
        float | None,
        ranged(
            ROBUST_QUANTILE,
            "Quantile of the buffers printed and plotted (default 0.95), and of the plan of "
            "--plan-eta-model.",
        ),
    ] = None,
    tactical: Annotated[
        str, typer.Option(help="Tactical method flown: none, rule, marl (recorded).")
    ] = "none",
    departure_error: DepartureErrorOpt = None,
    speed_factor_sd: SpeedFactorSdOpt = 0.0,
    runs: Annotated[int, ranged(POSITIVE_INT, "Simulated episodes to learn from.")] = 30,
    seed: Annotated[
        int, ranged(SEED, "Root seed of the learning episodes (keep it apart from the runs'.)")
    ] = LEARN_SEED,
    bin_s: Annotated[
        float, ranged(BIN_S, "Width of a bin of planned time since release (s).", "--bin")
    ] = 60.0,
    out: Annotated[Path, typer.Option(help="Model file to write (JSON).")] = Path("eta-model.json"),
    plot: Annotated[
        Path | None,
        typer.Option(help="Figure of the model (default: --out with .png)."),
    ] = None,
) -> None:
    """Learn an ETA-uncertainty model from simulated episodes; save it (JSON) and plot it."""
    limit_threads()
    from deconflict.experiments.experiment import ExperimentConfig
    from deconflict.strategic.options import StrategicOptions

    output_path(out, "the ETA model", (".json",))
    figure = plot if plot is not None else out.with_suffix(".png")
    output_path(figure, "the figure", IMAGE_FORMATS, "--plot")
    cfg = ExperimentConfig(
        scenario=generated.scenario,
        demand=generated.config(),
        strategic_method=strategic,
        strategic=StrategicOptions(
            min_distance_m=min_distance_m,
            eta_model=None if plan_eta_model is None else str(plan_eta_model),
            robust_quantile=None if plan_eta_model is None else robust_quantile,
        ),
        tactical_method=tactical,
        uncertainty=uncertainty(departure_error, speed_factor_sd),
        runs=runs,
        seed=seed,
    )
    from deconflict.experiments.eta_learning import learn_eta_model
    from deconflict.plots.eta_model import eta_model_figure
    from deconflict.strategic.options import DEFAULT_ROBUST_QUANTILE

    model = learn_eta_model(cfg, bin_s)
    model.save(out)
    q = robust_quantile if robust_quantile is not None else DEFAULT_ROBUST_QUANTILE
    eta_model_figure(model, q).savefig(figure, dpi=130)
    _print(model, q)
    console.print(f"model written to {out}, figure to {figure}")


def _print(model: EtaModel, q: float) -> None:
    import numpy as np
    from rich.table import Table

    from deconflict.strategic.eta_model import LEVELS

    p = model.provenance
    table = Table(
        title=f"{p['network']}: tactical {p['tactical']}, uncertainty {p['uncertainty_label']}, "
        f"{p['runs']} runs"
    )
    for col in ("τ (s)", "passages", "median (s)", "5 % (s)", "95 % (s)", f"buffer q={q:g} (s)"):
        table.add_column(col, justify="right")
    rows = np.asarray(model.quantiles_s)
    buffers = np.diag(model.pair_buffer_table(q))
    for k, row in enumerate(rows):
        lo, mid, hi = (np.interp(x, LEVELS, row) for x in (0.05, 0.5, 0.95))
        table.add_row(
            f"{k * model.bin_s:g}–{(k + 1) * model.bin_s:g}",
            str(model.samples[k]),
            f"{mid:.1f}",
            f"{lo:.1f}",
            f"{hi:.1f}",
            f"{buffers[k]:.1f}",
        )
    console.print(table)

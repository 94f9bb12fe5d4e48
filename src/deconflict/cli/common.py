"""Options and helpers shared by several commands."""

from __future__ import annotations

import functools
import inspect
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console

from deconflict.checks import FLIGHTS_PER_ROUTE, INTERVAL_S, SEED, Range
from deconflict.demand.levels import DEMAND_LEVELS_S, resolve_interval_s
from deconflict.errors import InputError
from deconflict.strategic.options import MIN_DISTANCE_M, ROBUST_QUANTILE

if TYPE_CHECKING:
    from deconflict.airspace import Network
    from deconflict.demand.uncertainty import Uncertainty
    from deconflict.experiments.experiment import DemandConfig

console = Console()


def option_name(param: Any) -> str:
    """The long name of a click parameter (``--seed``), as messages name it."""
    opts = list(getattr(param, "opts", None) or [])
    return max(opts, key=len) if opts else f"--{param.name.replace('_', '-')}"


def in_range(allowed: Range) -> Callable[..., Any]:
    """A typer callback that refuses a value outside ``allowed`` with an :class:`InputError`
    naming the option and the range (repeated options: every value)."""

    def check(param: typer.CallbackParam, value: Any) -> Any:
        for item in value if isinstance(value, list | tuple) else [value]:
            allowed.check(option_name(param), item)
        return value

    return check


def ranged(allowed: Range, help: str, *decls: str) -> Any:
    """A numeric ``typer.Option`` whose help ends with its range and whose value is checked
    against it at parse time (before anything heavy loads)."""
    return typer.Option(*decls, help=f"{help} Range: {allowed}.", callback=in_range(allowed))


def _exclusive(other: str) -> Callable[..., Any]:
    """A callback refusing this option when ``other`` (a parameter name) is also given."""

    def check(ctx: typer.Context, param: typer.CallbackParam, value: Any) -> Any:
        if value is not None and ctx.params.get(other) is not None:
            raise InputError(
                "--interval and --level both set the departure rate (--interval would win "
                "silently): give one of them"
            )
        return value

    return check


EtaModelOpt = Annotated[
    Path | None,
    typer.Option(
        help="ETA-uncertainty model (JSON from 'deconflict eta-model', learnt on the same "
        "network, tactical method and uncertainty): every forbidden release offset of a "
        "conflict-free plan is widened by its buffer (a robust plan; conflict-free methods "
        "only).",
    ),
]
RobustQuantileOpt = Annotated[
    float | None,
    ranged(
        ROBUST_QUANTILE,
        "Quantile of a pair's relative passage-time error that each buffer of --eta-model "
        "covers (default 0.95; only with --eta-model).",
    ),
]
"""A robust conflict-free plan (``plan``, ``simulate``)."""
MinDistanceOpt = Annotated[
    float | None,
    ranged(
        MIN_DISTANCE_M,
        "Separation D that a conflict-free plan keeps between every pair of nominal "
        "trajectories (m) (default 500, the well-clear distance; conflict-free methods only).",
        "--min-distance",
    ),
]
ScenarioOpt = Annotated[
    str,
    typer.Option(
        "--scenario", "-s", help="Built-in scenario name or path of a network .toml file."
    ),
]
LevelOpt = Annotated[
    str | None,
    typer.Option(
        help=f"Demand level: {', '.join(f'{k} (λ={v:g} s)' for k, v in DEMAND_LEVELS_S.items())}"
        " (default high; not with --interval).",
        callback=_exclusive("interval_s"),
    ),
]


def _interval_check(ctx: typer.Context, param: typer.CallbackParam, value: Any) -> Any:
    INTERVAL_S.check("--interval", value)
    return _exclusive("level")(ctx, param, value)


IntervalOpt = Annotated[
    float | None,
    typer.Option(
        "--interval",
        help=f"Custom mean inter-departure time λ per route (s), instead of --level. "
        f"Range: {INTERVAL_S}.",
        callback=_interval_check,
    ),
]
GeneratorOpt = Annotated[
    str,
    typer.Option(
        help="Departure-time generator: beta (SPEC default), poisson, uniform; or od: each run "
        "draws a day of the scenario's origin-destination demand model (dfw-city-v1)."
    ),
]
FlightsOpt = Annotated[int, ranged(FLIGHTS_PER_ROUTE, "Flights per route and episode.")]
SeedOpt = Annotated[int, ranged(SEED, "Root random seed.")]
MinSpacingOpt = Annotated[
    float | None,
    typer.Option(
        "--min-spacing",
        help="Minimum time between consecutive planned passages at every resource (s), "
        "alongside --capacity or alone (heuristic or milp planners). Range: (0, 3600] s.",
    ),
]


@dataclass(frozen=True)
class GeneratedDemand:
    """The five options that ``simulate`` and ``eta-model`` open with: the scenario and how
    its flights are drawn (:func:`demand_options`)."""

    scenario: str
    """Built-in scenario name or network file (``--scenario``)."""
    level: str | None
    """Demand level (``--level``; None: high, or ``--interval``)."""
    interval_s: float | None
    """Custom mean inter-departure time per route [s] (``--interval``)."""
    generator: str
    """Departure-time generator (``--generator``)."""
    flights_per_route: int
    """Flights per route and episode (``--flights-per-route``)."""

    def config(self, files: tuple[str, ...] = ()) -> DemandConfig:
        """The experiment's demand section (``files``: demand CSVs instead of the generator)."""
        from deconflict.experiments.experiment import DemandConfig

        return DemandConfig(
            level=self.level or "high",
            interval_s=self.interval_s,
            generator=self.generator,
            flights_per_route=self.flights_per_route,
            files=files,
        )


def option(name: str, annotation: Any, default: Any) -> inspect.Parameter:
    """One option of an :func:`option_block`: parameter ``name``, its typer annotation and
    default."""
    return inspect.Parameter(
        name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=annotation
    )


def option_block(
    options: Sequence[inspect.Parameter], into: str, build: Callable[..., Any]
) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """A decorator that declares ``options`` once for every command that shares them.

    The command has a parameter ``into`` where the options belong; its ``--help`` lists
    ``options`` in that place, and it is called with ``into=build(**their values)``. typer
    reads a command's options from its signature, so the wrapper's signature is the
    command's with ``into`` replaced by ``options``.
    """
    names = [p.name for p in options]

    def decorate(command: Callable[..., None]) -> Callable[..., None]:
        own = list(inspect.signature(command, eval_str=True).parameters.values())
        at = [p.name for p in own].index(into)  # a ValueError names a command without it

        @functools.wraps(command)
        def wrapper(**values: Any) -> None:
            command(**{into: build(**{n: values.pop(n) for n in names})}, **values)

        keyword = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own]
        signature = inspect.Signature([*keyword[:at], *options, *keyword[at + 1 :]])
        wrapper.__signature__ = signature  # type: ignore[attr-defined]
        wrapper.__annotations__ = {k: v for k, v in command.__annotations__.items() if k != into}
        return wrapper

    return decorate


demand_options = option_block(
    (
        option("scenario_name", ScenarioOpt, "icm-paper-v1"),
        option("level", LevelOpt, None),
        option("interval_s", IntervalOpt, None),
        option("generator", GeneratorOpt, "beta"),
        option("flights_per_route", FlightsOpt, 10),
    ),
    "generated",
    lambda scenario_name, **rest: GeneratedDemand(scenario=scenario_name, **rest),
)
"""The options of :class:`GeneratedDemand` (``simulate``, ``eta-model``), handed to the
command as its parameter ``generated``."""


def scenario(name: str) -> Network:
    """Load a scenario, as the CLI does everywhere."""
    from deconflict.airspace import load_scenario

    return load_scenario(name)


def interval(level: str | None, interval_s: float | None) -> float:
    """λ [s] from --level / --interval (not both)."""
    if level is not None and interval_s is not None:
        raise InputError("--interval and --level both set the departure rate: give one of them")
    INTERVAL_S.check("--interval", interval_s)
    return resolve_interval_s(level, interval_s)


def print_json(data: Any) -> None:
    """One JSON object on stdout (NaN -> null), nothing else."""
    from deconflict.experiments.rundir import to_jsonable

    typer.echo(json.dumps(to_jsonable(data)))


def limit_threads() -> None:
    """Keep numeric libraries to one thread: our parallelism is over episodes, not inside BLAS."""
    from deconflict import threads

    threads.limit_threads()


SHIPPED_POLICIES_HELP = (
    "marl-wide, the default; marl-c7; marl-c7-paper; marl-c7-capped; marl-c7-capped-vf; "
    "marl-c10, marl-c10-s1, marl-c10-s2; marl-city"
)
"""The shipped policies for ``--model`` help, as static text: naming them from
``deconflict.rl.inference.SHIPPED_MODELS`` would import it at start-up (a test keeps the two
in step)."""


IMAGE_FORMATS = (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif")
"""Figure file suffixes that matplotlib writes without extra backends."""


def _writable_folder(folder: Path, option: str, path: Path) -> None:
    """``folder`` (the nearest existing one) must be a folder we may create files in."""
    if not folder.is_dir():
        raise InputError(
            f"cannot write {option} '{path}': '{folder}' is a file, not a folder: "
            "choose a path in a folder"
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(
            f"cannot write {option} '{path}': folder '{folder}' is not writable: "
            "choose another folder"
        )


def output_path(
    path: Path | None, what: str, suffixes: tuple[str, ...] = (), option: str = "--out"
) -> Path | None:
    """Check an output *file* before any work: its folder exists and is writable, the path is
    not a folder, and (if ``suffixes`` are given) its suffix is one of them.

    An existing file is overwritten (that is what naming it asks for).

    Raises:
        InputError: naming the option, the path and the fix.
    """
    if path is None:
        return None
    where = f"{what} ({option})"
    if path.is_dir():
        raise InputError(
            f"cannot write {where} '{path}': it is a folder; give a file name, e.g. "
            f"'{path / ('out' + (suffixes[0] if suffixes else ''))}'"
        )
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputError(
            f"cannot write {where} '{path}': unknown format '{path.suffix or path.name}', "
            f"use one of {', '.join(suffixes)}"
        )
    if not path.parent.exists():
        # nearest existing ancestor: a file there means the path can never exist
        ancestor = next((p for p in path.parents if p.exists()), Path("."))
        if not ancestor.is_dir():
            _writable_folder(ancestor, where, path)
        raise InputError(f"cannot write {where} '{path}': folder '{path.parent}' does not exist")
    _writable_folder(path.parent, where, path)
    if path.exists() and not os.access(path, os.W_OK):
        raise InputError(f"cannot write {where} '{path}': the file is read-only")
    return path


def output_dir(path: Path, what: str, option: str = "--out") -> Path:
    """Check an output *folder* before any work: it is a folder, or can be created (every
    missing parent is made, as ``mkdir -p`` does); it is not made here.

    Raises:
        InputError: the path is a file, lies under a file, or its folder is not writable.
    """
    where = f"{what} ({option})"
    if path.exists():
        if not path.is_dir():
            raise InputError(
                f"cannot use {where} '{path}': it is a file, not a folder: give a folder name"
            )
        _writable_folder(path, where, path)
        return path
    ancestor = next((p for p in path.parents if p.exists()), Path("."))
    _writable_folder(ancestor, where, path)
    return path


BasisOpt = Annotated[
    str,
    typer.Option(
        help="Basis of the safety numbers: default (exact, consistent estimator, collisions end "
        "both flights) or paper (the authors' counting: 5 s instants, hours to N_2 + 100 m, "
        "follower deleted, P = 5.038e-3)."
    ),
]
OnMacOpt = Annotated[
    str | None,
    typer.Option(
        "--on-mac",
        help="At a MAC: remove-both, remove-follower or continue (default: the basis' own: "
        "remove-both on default, remove-follower on paper).",
    ),
]
PMacOpt = Annotated[
    str | None,
    typer.Option(
        "--p-mac",
        help="P(MAC|NMAC): a number (on the basis' own count; VALUE:BASIS to name it), 'paper', "
        "or a pmac.json from 'experiment pmac'. Default: the value stored with the scenario "
        "(paper basis: 5.038e-3).",
    ),
]


DepartureErrorOpt = Annotated[
    str | None,
    typer.Option(
        help="Departure-time error added to every planned release: DIST:SD or "
        "DIST:MEAN:SD in seconds, DIST normal, uniform or lognormal (a delay), e.g. "
        "normal:15. Off by default."
    ),
]
SpeedFactorSdOpt = Annotated[
    float,
    typer.Option(
        help="Spread of each flight's cruise-speed factor 1 + N(0, SD) (wind, "
        "performance), e.g. 0.03. Range: 0 to 0.5. Off (0) by default."
    ),
]
"""ETA uncertainty of the flown departures and speeds (``simulate``, the studies)."""


def uncertainty(departure_error: str | None, speed_factor_sd: float) -> Uncertainty:
    """The :class:`~deconflict.demand.uncertainty.Uncertainty` of ``--departure-error`` and
    ``--speed-factor-sd`` (checked: a bad value is an :class:`InputError` naming it)."""
    from deconflict.demand.uncertainty import Uncertainty, parse_departure_error

    return Uncertainty(*parse_departure_error(departure_error), speed_factor_sd)


RunOutOpt = Annotated[
    Path | None, typer.Option(help="Run directory (default runs/simulate/<UTC time>).")
]
JsonOpt = Annotated[
    bool, typer.Option("--json", help="Print one JSON object on stdout instead of a table.")
]
OverwriteOpt = Annotated[
    bool,
    typer.Option(
        help="Replace the run in --out. Without it, the same experiment resumes (or is "
        "reported complete) and a different one is refused."
    ),
]
"""Options of the commands that write a run folder (``simulate``, ``run``)."""

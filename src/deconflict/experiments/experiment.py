"""One experiment, fully described: the nested, frozen configuration behind every Monte Carlo run.

An :class:`ExperimentConfig` holds everything that decides a run's numbers: scenario, demand,
strategic method and options, tactical method and options, simulation timing, metrics basis,
runs and seed. It is the only thing that builds a
:class:`~deconflict.experiments.montecarlo.MonteCarloSpec` (:meth:`ExperimentConfig.build`):
``deconflict simulate`` fills it from its options, the study grid fills it from a
:class:`~deconflict.experiments.config.RunConfig`, and ``deconflict run FILE`` reads it from TOML.
Every ``simulate`` run directory holds the ``experiment.toml`` that reproduces it.

TOML layout (every key optional; an unknown key is an error naming it and the file)::

    scenario = "icm-paper-v1"
    runs = 30            # or "auto", with max_runs (and auto_step)
    seed = 0
    batch_size = 256

    [demand]             # level or interval_s; files = ["a.csv", ...] instead of a generator
    level = "high"
    generator = "beta"
    flights_per_route = 10

    [strategic]          # method plus the fields of StrategicOptions
    method = "milp"
    capacity = 7

    [tactical]           # method plus the fields of TacticalOptions
    method = "rule"

    [sim]                # the fields of SimConfig
    decision_interval_s = 5.0

    [metrics]
    basis = "default"    # p_mac = "0.26" or "paper" or a pmac.json; beta = 0.005
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from deconflict.checks import POSITIVE_INT, SEED
from deconflict.demand.levels import OD_GENERATOR
from deconflict.demand.uncertainty import Uncertainty
from deconflict.errors import InputError
from deconflict.experiments.sections import DemandConfig, MetricsConfig
from deconflict.experiments.tomlfile import (
    check_type,
    drop_none,
    read_toml,
    relative_to,
    section,
)
from deconflict.sim.config import SimConfig
from deconflict.strategic.options import (
    STRATEGIC_METHODS,
    StrategicOptions,
    check_method_options,
)
from deconflict.tactical.options import TacticalOptions

if TYPE_CHECKING:
    from deconflict.airspace.network import Network
    from deconflict.experiments.montecarlo import MonteCarloSpec
    from deconflict.metrics.basis import MacModel

TACTICAL_METHOD_NAMES = ("none", "rule", "marl")
"""Tactical methods (the method registry's names; checked against it in the tests)."""


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything that decides the numbers of one Monte Carlo experiment."""

    scenario: str = "icm-paper-v1"
    """Built-in scenario name or network file."""
    demand: DemandConfig = field(default_factory=DemandConfig)
    strategic_method: str = "separation"
    """``separation`` (Δ only), ``milp`` or ``heuristic``."""
    strategic: StrategicOptions = field(default_factory=StrategicOptions)
    tactical_method: str = "none"
    """``none``, ``rule`` or ``marl``."""
    tactical: TacticalOptions = field(default_factory=TacticalOptions)
    sim: SimConfig = field(default_factory=SimConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    """ETA uncertainty of the flown departures and speeds (off by default)."""
    runs: int | str = 30
    """Runs, or ``"auto"``: batches of ``auto_step`` until the TLS verdict is decided."""
    max_runs: int | None = None
    """Cap of ``runs = "auto"`` (required with it)."""
    auto_step: int = 30
    """Runs per look of ``runs = "auto"``."""
    seed: int = 0
    """Root seed: run k uses child k of ``SeedSequence(seed)``."""
    batch_size: int = 256
    """Episodes simulated together (does not change results)."""

    def __post_init__(self) -> None:
        if self.strategic_method not in STRATEGIC_METHODS:
            raise InputError(
                f"unknown strategic method '{self.strategic_method}': "
                f"use one of {', '.join(STRATEGIC_METHODS)}"
            )
        if self.tactical_method not in TACTICAL_METHOD_NAMES:
            raise InputError(
                f"unknown tactical method '{self.tactical_method}': "
                f"use one of {', '.join(TACTICAL_METHOD_NAMES)}"
            )
        if self.tactical.model is not None and self.tactical_method != "marl":
            raise InputError(
                f"--model is for --tactical marl (the tactical method is {self.tactical_method})"
            )
        self._check_unused_options()
        if isinstance(self.runs, str):
            if self.runs != "auto":
                raise InputError(f"runs '{self.runs}': give a number of runs or 'auto'")
            if self.max_runs is None:
                raise InputError("runs auto needs a cap: add --max-runs N (e.g. --max-runs 600)")
            if self.auto_step < 1:
                raise InputError(f"--auto-step must be >= 1 (got {self.auto_step})")
            if self.max_runs < self.auto_step:
                raise InputError(
                    f"--max-runs {self.max_runs} is below one batch of --auto-step "
                    f"{self.auto_step}: raise --max-runs to at least {self.auto_step}"
                )
            if len(self.demand.files) > 1:
                raise InputError("runs auto cannot be used with several demand files")
        elif isinstance(self.runs, bool) or not POSITIVE_INT.contains(self.runs):
            raise InputError(f"--runs must be >= 1 (got {self.runs})")
        elif len(self.demand.files) > 1 and self.runs != len(self.demand.files):
            raise InputError(
                f"--runs {self.runs} with {len(self.demand.files)} demand files: several files "
                "give one run each; leave --runs out (or give one --demand file to fly it in "
                "every run)"
            )
        SEED.check("--seed", self.seed)
        POSITIVE_INT.check("--batch-size", self.batch_size)
        if self.demand.generator == OD_GENERATOR:  # refused here, before any task is sent out
            from deconflict.demand.od import scenario_od_model_path

            scenario_od_model_path(self.scenario)
        if self.max_runs is not None:
            POSITIVE_INT.check("--max-runs", self.max_runs)

    def _check_unused_options(self) -> None:
        """Options that would do nothing with the chosen methods are refused, naming the
        option and the method it needs (a silently ignored option reads as a result)."""
        t, s = self.tactical, self.strategic
        if self.tactical_method != "rule":
            named = [
                name
                for name, value in (
                    ("--rule-preset", t.preset),
                    ("--d-ls", t.d_ls_m),
                    ("--d-hs", t.d_hs_m),
                )
                if value is not None
            ]
            if named:
                raise InputError(
                    f"{', '.join(named)}: only for --tactical rule (the tactical method is "
                    f"{self.tactical_method}); add --tactical rule or leave "
                    f"{'them' if len(named) > 1 else 'it'} out"
                )
        check_method_options(self.strategic_method, s)
        if self.runs != "auto":
            if self.max_runs is not None:
                raise InputError(
                    f"--max-runs {self.max_runs} only applies to --runs auto (runs is "
                    f"{self.runs}): add --runs auto or leave --max-runs out"
                )
            if self.auto_step != 30:
                raise InputError(
                    f"--auto-step {self.auto_step} only applies to --runs auto (runs is "
                    f"{self.runs}): add --runs auto or leave --auto-step out"
                )

    # ------------------------------------------------------------------ building

    @property
    def first_runs(self) -> int:
        """Runs of the first pass (all of them, or the first look of ``auto``)."""
        return self.auto_step if self.runs == "auto" else int(self.runs)

    def load_network(self) -> Network:
        """The scenario's network."""
        from deconflict.airspace import load_scenario

        return load_scenario(self.scenario)

    def build(self, network: Network | None = None, first_run: int = 0) -> MonteCarloSpec:
        """The Monte Carlo spec of the first pass (demand read, planner and policy built)."""
        from deconflict.demand import load_schedule
        from deconflict.demand.levels import resolve_interval_s
        from deconflict.demand.od import scenario_od_model
        from deconflict.experiments.montecarlo import DemandSpec, MonteCarloSpec
        from deconflict.methods import make_hook_factory
        from deconflict.strategic.registry import make_planner

        net = network if network is not None else self.load_network()
        d = self.demand
        tables = tuple(load_schedule(Path(f), net) for f in d.files)
        demand = DemandSpec(
            generator=d.generator,
            interval_s=resolve_interval_s(d.level, d.interval_s),
            flights_per_route=d.flights_per_route,
            schedule=tables[0] if len(tables) == 1 else None,
            schedules=tables if len(tables) > 1 else (),
            sources=d.files if len(tables) > 1 else (),
            od=scenario_od_model(self.scenario) if d.generator == OD_GENERATOR else None,
        )
        if self.strategic.eta_model is not None:  # refused before any episode flies
            from deconflict.strategic.eta_model import EtaModel

            EtaModel.load(Path(self.strategic.eta_model)).check_matches(
                self.strategic.eta_model,
                net,
                self.tactical_method,
                dataclasses.asdict(self.uncertainty),
            )
        return MonteCarloSpec(
            network=net,
            demand=demand,
            sim=self.sim,
            planner=make_planner(self.strategic_method, self.strategic),
            hooks=make_hook_factory(self.tactical_method, self.tactical, net, self.sim),
            runs=self.first_runs,
            seed=self.seed,
            first_run=first_run,
            batch_size=self.batch_size,
            uncertainty=self.uncertainty,
        )

    def mac_model(self, network: Network) -> MacModel:
        """The MAC model: the P values stored with the scenario, ``metrics.p_mac`` on top."""
        from deconflict.airspace.scenarios import safety_constants_path
        from deconflict.metrics.basis import get_basis, resolve_mac_model

        return resolve_mac_model(
            self.metrics.p_mac,
            get_basis(self.metrics.basis),
            network.name,
            safety_constants_path(self.scenario),
            fallback=safety_constants_path("icm-paper-v1"),
            beta=self.metrics.beta,
        )

    # ------------------------------------------------------------------ files

    def to_dict(self) -> dict[str, Any]:
        """Nested plain data (None values left out: TOML has no null)."""
        top = {
            "scenario": self.scenario,
            "runs": self.runs,
            "max_runs": self.max_runs,
            "auto_step": self.auto_step,
            "seed": self.seed,
            "batch_size": self.batch_size,
            "demand": {**dataclasses.asdict(self.demand), "files": list(self.demand.files)},
            "strategic": {"method": self.strategic_method, **dataclasses.asdict(self.strategic)},
            "tactical": {
                "method": self.tactical_method,
                **dataclasses.asdict(self.tactical),
                "model": None if self.tactical.model is None else str(self.tactical.model),
            },
            "sim": dataclasses.asdict(self.sim),
            "metrics": dataclasses.asdict(self.metrics),
            "uncertainty": dataclasses.asdict(self.uncertainty),
        }
        return drop_none(top)

    def to_toml(self) -> str:
        """The TOML text that :meth:`from_toml` reads back to an equal configuration."""
        import tomli_w

        header = "# deconflict experiment: `deconflict run THIS_FILE` reproduces the run\n"
        return header + tomli_w.dumps(self.to_dict())

    def save(self, path: Path) -> None:
        """Write :meth:`to_toml` to ``path``."""
        Path(path).write_text(self.to_toml(), encoding="utf-8")

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | None = None) -> ExperimentConfig:
        """The configuration of nested plain data; unknown keys and bad values are
        :class:`InputError` naming the key (and ``source``)."""
        try:
            return _from_dict(cls, data)
        except InputError as exc:
            if source is not None and exc.source is None:
                raise InputError(str(exc), source=source) from None
            raise
        except (TypeError, ValueError) as exc:
            raise InputError(f"bad experiment configuration: {exc}", source=source) from None

    @classmethod
    def from_toml(cls, path: Path) -> ExperimentConfig:
        """Read an experiment file."""
        path = Path(path)
        data = read_toml(path, "experiment file")
        return cls.from_dict(relative_to(data, path.parent), source=str(path))


__all__ = [
    "DemandConfig",
    "ExperimentConfig",
    "MetricsConfig",
    "SimConfig",
    "StrategicOptions",
    "TacticalOptions",
]

SECTIONS: dict[str, Any] = {
    "demand": DemandConfig,
    "strategic": StrategicOptions,
    "tactical": TacticalOptions,
    "sim": SimConfig,
    "metrics": MetricsConfig,
    "uncertainty": Uncertainty,
}
"""Sections of the file and the dataclass each one fills."""
_TOP = ("scenario", "runs", "max_runs", "auto_step", "seed", "batch_size")


def _from_dict(cls: type[ExperimentConfig], data: dict[str, Any]) -> ExperimentConfig:
    for key in data:
        if key not in _TOP and key not in SECTIONS:
            raise InputError(f"unknown key '{key}': use one of {', '.join([*_TOP, *SECTIONS])}")
    kwargs: dict[str, Any] = {k: data[k] for k in _TOP if k in data}
    for key in ("max_runs", "auto_step", "seed", "batch_size"):
        check_type(key, 0, kwargs.get(key))
    check_type("scenario", "", kwargs.get("scenario"))
    if isinstance(kwargs.get("runs"), bool) or not isinstance(kwargs.get("runs", 1), int | str):
        raise InputError(f"runs must be a number of runs or 'auto' (got {kwargs['runs']!r})")
    demand = section("demand", DemandConfig, data.get("demand", {}))
    if "files" in demand:
        files = demand["files"]
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise InputError("[demand] files must be a list of file names")
        demand["files"] = tuple(files)
    kwargs["demand"] = DemandConfig(**demand)
    strategic = section("strategic", StrategicOptions, data.get("strategic", {}), ("method",))
    kwargs["strategic_method"] = strategic.pop("method", "separation")
    kwargs["strategic"] = StrategicOptions(**strategic)
    tactical = section("tactical", TacticalOptions, data.get("tactical", {}), ("method",))
    kwargs["tactical_method"] = tactical.pop("method", "none")
    if tactical.get("model") is not None:
        tactical["model"] = Path(tactical["model"])
    kwargs["tactical"] = TacticalOptions(**tactical)
    kwargs["sim"] = SimConfig(**section("sim", SimConfig, data.get("sim", {})))
    kwargs["metrics"] = MetricsConfig(**section("metrics", MetricsConfig, data.get("metrics", {})))
    kwargs["uncertainty"] = Uncertainty(
        **section("uncertainty", Uncertainty, data.get("uncertainty", {}))
    )
    return cls(**kwargs)

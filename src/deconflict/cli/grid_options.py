"""The options that ``experiment capacity-sweep`` and ``comparison`` share (and that
``strategic-frontier`` fills with its own fixed values): declared once (:data:`grid_options`),
checked once (:meth:`GridOptions.parse`), run through one call (:func:`run_study`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from deconflict.cli.common import (
    BasisOpt,
    DepartureErrorOpt,
    GeneratorOpt,
    OnMacOpt,
    ScenarioOpt,
    SpeedFactorSdOpt,
    option,
    option_block,
)
from deconflict.cli.common import uncertainty as _uncertainty
from deconflict.cli.grid import (
    AddressOpt,
    BackendOpt,
    ChunkOpt,
    DetectionOpt,
    ModelOpt,
    PMacOpt,
    PMacRunsOpt,
    RunsOpt,
    SeedOpt,
    WorkersOpt,
    check_pmac_runs,
    check_runs,
    model_arg,
    open_study,
    resolve_p_mac,
    study_context,
    uncertainty_meta,
)
from deconflict.experiments.paper import PAPER_SCENARIO
from deconflict.metrics.basis import Basis

if TYPE_CHECKING:
    from deconflict.demand.uncertainty import Uncertainty
    from deconflict.experiments.rundir import StudyFolder
    from deconflict.experiments.studies import StudyContext


@dataclass(frozen=True)
class GridOptions:
    """The options that ``experiment capacity-sweep`` and ``comparison`` share, checked once
    (:meth:`parse`), and what their study folder records of them (:meth:`meta`)."""

    scenario: str
    """Built-in scenario name or network file that every configuration flies."""
    generator: str
    """Demand generator of every configuration (``od``: the scenario's OD model)."""
    runs: int
    seed: int
    p_mac: str | None
    pmac_runs: int
    detection: str
    model: str | None
    """The policy file, resolved and checked (:func:`model_arg`), or None for the default."""
    basis: Basis
    on_mac: str | None
    uncertainty: Uncertainty
    grid: tuple[int | None, str, str | None, int]
    """``--workers``, ``--backend``, ``--address``, ``--chunk`` (never change results)."""

    @classmethod
    def parse(cls, params: dict[str, Any]) -> GridOptions:
        """The options of a command's parsed parameters (``typer.Context.params``)."""
        from deconflict.metrics.basis import get_basis

        check_runs(params["runs"])
        check_pmac_runs(params["p_mac"], params["pmac_runs"])
        model = params["model"]
        same = ("runs", "seed", "p_mac", "pmac_runs", "detection", "on_mac")
        return cls(
            **{name: params[name] for name in same},
            scenario=params["scenario_name"],
            generator=params["generator"],
            model=model_arg(None if model is None else Path(model), params["detection"]),
            basis=get_basis(params["basis"]),
            uncertainty=_uncertainty(params["departure_error"], params["speed_factor_sd"]),
            grid=(params["workers"], params["backend"], params["address"], params["chunk"]),
        )

    def study_fields(self) -> dict[str, Any]:
        """The fields that :class:`~deconflict.experiments.study.SweepStudy` and
        :class:`~deconflict.experiments.study.ComparisonStudy` take from these options."""
        return {
            "runs": self.runs,
            "detection": self.detection,
            "model": self.model,
            "basis": self.basis,
            "on_mac": self.on_mac,
            "uncertainty": self.uncertainty,
            "scenario": self.scenario,
            "generator": self.generator,
        }

    def meta(self) -> dict[str, Any]:
        """The options that change results, as the study's configuration file records them
        (the scenario only when it is not the paper's, so older folders still resume)."""
        return {
            **({} if self.scenario == PAPER_SCENARIO else {"scenario": self.scenario}),
            **({} if self.generator == "beta" else {"generator": self.generator}),
            "runs": self.runs,
            "seed": self.seed,
            "p_mac": self.p_mac,
            "pmac_runs": self.pmac_runs,
            "detection": self.detection,
            "model": self.model,
            "basis": self.basis.name,
            "on_mac": self.on_mac or self.basis.on_mac,
            "uncertainty": uncertainty_meta(self.uncertainty),
        }


def run_study(
    study: Any, name: str, params: dict[str, Any], opts: GridOptions, command: typer.Context
) -> tuple[StudyContext, StudyFolder, dict[str, Any]]:
    """Open the study's folder (``command``'s ``--out``) for its options (``params``, the
    study's own, then the shared ``opts``; ``command`` is recorded to replay it), resolve
    P(MAC|NMAC) and run it there."""
    from deconflict.experiments.rundir import write_json

    out, overwrite = command.params["out"], command.params["overwrite"]
    folder = open_study(out, name, {**params, **opts.meta()}, overwrite, command)
    with study_context(folder, opts.seed, *opts.grid) as ctx:
        mac = resolve_p_mac(
            opts.p_mac,
            ctx,
            opts.pmac_runs,
            opts.basis,
            folder.path,
            opts.uncertainty,
            opts.scenario,
        )
        write_json(folder.path / "p_mac.json", mac.config())
        result = study.run(ctx, mac, folder.path)
    return ctx, folder, result


grid_options = option_block(
    (
        option("runs", RunsOpt, 30),
        option("scenario_name", ScenarioOpt, PAPER_SCENARIO),
        option("generator", GeneratorOpt, "beta"),
        option("seed", SeedOpt, 0),
        option("workers", WorkersOpt, None),
        option("backend", BackendOpt, "local"),
        option("address", AddressOpt, None),
        option("chunk", ChunkOpt, 10),
        option("p_mac", PMacOpt, None),
        option("pmac_runs", PMacRunsOpt, 200),
        option("detection", DetectionOpt, "forward"),
        option("model", ModelOpt, None),
        option("basis", BasisOpt, "default"),
        option("on_mac", OnMacOpt, None),
        option("departure_error", DepartureErrorOpt, None),
        option("speed_factor_sd", SpeedFactorSdOpt, 0.0),
    ),
    "shared",
    lambda **values: GridOptions.parse(values),
)
"""The options that ``capacity-sweep`` and ``comparison`` share, declared once and handed to
the command, checked, as its parameter ``shared`` (a :class:`GridOptions`)."""

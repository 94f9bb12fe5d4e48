"""``deconflict reproduce``: every study of SPEC §6 into one folder, then ``report.md``.

All studies share one :class:`EpisodeStore` (``<out>/episodes.csv``), so a
configuration that two studies need is simulated once, and running the same
command again after an interruption resumes where it stopped.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from deconflict.demand.uncertainty import Uncertainty
from deconflict.experiments.config import RunConfig
from deconflict.experiments.frontier import (
    FRONTIER_UNCERTAINTY,
    FrontierStudy,
    default_planners,
)
from deconflict.experiments.paper import LEVELS
from deconflict.experiments.reproduce_figures import dcb_figures, learning_figures
from deconflict.experiments.rundir import file_sha256, write_json
from deconflict.experiments.speed import run_speed_curves
from deconflict.experiments.studies import StudyContext
from deconflict.experiments.study import (
    ComparisonStudy,
    GridStudy,
    MarlSpreadStudy,
    PmacStudy,
    Study,
    SweepStudy,
)
from deconflict.metrics.basis import BASES, MacModel, measured_p_values, parse_p_mac

CITY_SCENARIO = "dfw-city-v1"
"""The city of ``reproduce --city``."""
CITY_FOLDER = "city"
"""Sub-folder of the report folder that the city study saves into."""


@dataclass(frozen=True)
class ReproduceSpec:
    """Sizes of a reproduction (the full one by default; :meth:`quick` for a fast check)."""

    runs: int = 30
    """Runs per configuration of the sweep, the comparison and the sensitivity study."""
    pmac_runs: int = 200
    """Unmitigated runs for P(MAC|NMAC)."""
    capacities: tuple[int, ...] = tuple(range(1, 12))
    """Capacities of the sweep."""
    tacticals: tuple[str, ...] = ("none", "rule", "marl")
    """Tactical methods of the sweep."""
    levels: tuple[str, ...] = LEVELS
    """Demand levels of the comparison."""
    sensitivity_capacities: tuple[int, ...] = (2, 4, 7)
    """Capacities of the ETA sensitivity study (geometry vs the authors' fixed ETAs)."""
    detection: str = "forward"
    model: str | None = None
    """Learned policy (None = the shipped one)."""
    p_mac: str | None = None
    """P(MAC|NMAC) for the default basis instead of the one measured here (``--p-mac``: a
    number on the default basis' count, ``VALUE:BASIS``, or a ``pmac.json``)."""
    bases: tuple[str, ...] = ("default", "paper")
    """Bases of the safety numbers the sweep and the comparison are run on (``default`` always;
    ``paper`` beside it unless left out)."""
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    """ETA uncertainty of every study's runs, P(MAC|NMAC) included (off: the paper's
    setting)."""
    frontier_capacities: tuple[int, ...] = (1, 4, 7)
    """Window DCB capacities of the strategic frontier (the reproduction's frontier is a cut of
    ``experiment strategic-frontier``'s default grid, to keep the main job a few minutes long;
    the capacity sweep has every C)."""
    frontier_spacings_s: tuple[float, ...] = (11.0, 15.0)
    """Time spacings of the strategic frontier [s]."""
    frontier_distances_m: tuple[float, ...] = (150.0, 500.0)
    """Conflict-free separation distances of the strategic frontier [m]."""
    frontier_levels: tuple[str, ...] = ("high",)
    """Demand levels of the strategic frontier."""
    frontier_tacticals: tuple[str, ...] = ("none", "rule")
    """Tactical methods of the strategic frontier."""
    city: bool = False
    """Add the city study: the sweep's tactical methods at :attr:`city_capacities` on
    :data:`CITY_SCENARIO`, each run a day of its OD model, planned by the DCB heuristic."""
    city_capacities: tuple[int, ...] = (4, 7, 11)
    """Capacities of the city study."""
    quick: bool = False

    @classmethod
    def quick_spec(cls, **kw: Any) -> ReproduceSpec:
        """The same pipeline with 4 runs per configuration and 40 for P(MAC|NMAC), and a
        strategic frontier of four planners, high demand, no tactical and rule-based."""
        frontier: dict[str, Any] = {
            "frontier_capacities": (4, 7),
            "frontier_spacings_s": (15.0,),
            "frontier_distances_m": (300.0,),
            "frontier_levels": ("high",),
            "frontier_tacticals": ("none", "rule"),
        }
        return cls(runs=4, pmac_runs=40, quick=True, **{**frontier, **kw})


def frontier_study(spec: ReproduceSpec, figures: Path) -> FrontierStudy:
    """The strategic frontier of the reproduction, without ETA uncertainty and with the
    reproduction's (σ = 15 s and 3 % when the reproduction has none)."""
    noise = spec.uncertainty if spec.uncertainty.active else FRONTIER_UNCERTAINTY
    return FrontierStudy(
        default_planners(
            spec.frontier_capacities, spec.frontier_spacings_s, spec.frontier_distances_m
        ),
        spec.frontier_tacticals,
        spec.frontier_levels,
        (Uncertainty(), noise),
        spec.runs,
        spec.detection,
        spec.model,
        figures=figures,
    )


def sensitivity_configs(spec: ReproduceSpec) -> list[RunConfig]:
    """No tactical method under MILP DCB with geometric ETAs and with the authors' fixed ETAs,
    plus the two DCB+tactical rows of the comparison with the authors' ETAs."""
    u = spec.uncertainty
    configs = []
    for eta in ("geometry", "paper"):
        for c in spec.sensitivity_capacities:
            configs.append(RunConfig(strategic="milp", capacity=c, eta_mode=eta, uncertainty=u))
        configs.append(
            RunConfig(strategic="milp", capacity=4, tactical="rule", eta_mode=eta, uncertainty=u)
        )
        configs.append(
            RunConfig(
                strategic="milp",
                capacity=7,
                tactical="marl",
                eta_mode=eta,
                detection=spec.detection,
                model=spec.model,
                uncertainty=u,
            )
        )
    return configs


POLICY_ROWS: tuple[tuple[str, int | None], ...] = (
    ("separation", None),
    ("milp", 4),
    ("milp", 7),
    ("milp", 10),
)
"""(strategic method, capacity) at which every shipped policy is compared (high demand)."""


def policy_configs(spec: ReproduceSpec) -> list[RunConfig]:
    """MARL with each shipped policy, without DCB and at C = 4, 7, 10 (the default policy as
    ``model=None``, so its episodes are shared with the sweep and the comparison)."""
    from deconflict.rl.inference import SHIPPED_MODELS

    configs = []
    for k, name in enumerate(SHIPPED_MODELS):
        for strategic, cap in POLICY_ROWS:
            configs.append(
                RunConfig(
                    strategic=strategic,
                    capacity=cap,
                    tactical="marl",
                    detection=spec.detection,
                    model=None if k == 0 else name,
                    uncertainty=spec.uncertainty,
                )
            )
    return configs


def previous_invocations(path: Path) -> list[dict[str, Any]]:
    """Invocations recorded in an earlier ``reproduce.json`` of the folder (resumed runs)."""
    import json

    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    runs = data.get("invocations", [])
    return runs if isinstance(runs, list) else []


def model_training(path: Path) -> dict[str, Any]:
    """How a policy was trained, from its file: capacity, planner, episodes, update kept."""
    import json

    from deconflict.rl.model import load_model

    _, _, extra = load_model(path)
    try:
        cfg = json.loads(extra.get("train_config", "{}"))
    except (TypeError, ValueError):
        cfg = {}
    return {
        "capacity": cfg.get("capacity"),
        "dcb_method": cfg.get("dcb_method"),
        "episodes": cfg.get("episodes"),
        "episodes_per_update": cfg.get("episodes_per_update"),
        "update": extra.get("update"),
        "delay_penalty": float((cfg.get("reward") or {}).get("delay_penalty") or 0.0),
        **({"mixture": cfg["mixture"]} if cfg.get("mixture") else {}),
        **({"init_model": cfg["init_model"]} if cfg.get("init_model") else {}),
    }


def shipped_policy_training() -> list[dict[str, Any]]:
    """Name, file SHA-256 and :func:`model_training` of every shipped policy, the default
    first: saved in ``reproduce.json``, so the report needs no model file (nor torch)."""
    from deconflict.rl.inference import SHIPPED_MODELS, shipped_model_path

    out = []
    for name in SHIPPED_MODELS:
        path = shipped_model_path(name)
        out.append({"name": name, "sha256": file_sha256(path), **model_training(path)})
    return out


def pmac_studies(spec: ReproduceSpec) -> list[tuple[str, Study, str]]:
    """P(MAC|NMAC) with collisions ending both flights and, for the paper basis, with the
    follower deleted: (timing key, study, sub-folder)."""
    u = spec.uncertainty
    studies: list[tuple[str, Study, str]] = [("pmac", PmacStudy(spec.pmac_runs, uncertainty=u), "")]
    if "paper" in spec.bases:
        paper = PmacStudy(
            spec.pmac_runs, on_mac="remove-follower", file="pmac_paper.json", uncertainty=u
        )
        studies.append(("pmac", paper, ""))
    return studies


def reproduction_studies(spec: ReproduceSpec, figures: Path) -> list[tuple[str, Study, str]]:
    """Every study after P(MAC|NMAC), in order: (timing key, study, sub-folder of the
    report folder it saves into)."""
    studies: list[tuple[str, Study, str]] = []
    for name in spec.bases:
        basis = BASES[name]
        sub = "" if name == "default" else "paper_basis"
        suffix = "" if name == "default" else "_paper_basis"
        studies += [
            (
                f"capacity_sweep_{name}",
                SweepStudy(
                    spec.capacities,
                    spec.tacticals,
                    spec.runs,
                    "high",
                    spec.detection,
                    spec.model,
                    basis,
                    figure=figures / f"capacity_sweep{suffix}.png",
                    uncertainty=spec.uncertainty,
                ),
                sub,
            ),
            (
                f"comparison_{name}",
                ComparisonStudy(
                    spec.runs,
                    spec.levels,
                    spec.detection,
                    spec.model,
                    basis,
                    figure=figures / "comparison.png",
                    draw=name == "default",
                    uncertainty=spec.uncertainty,
                ),
                sub,
            ),
            (
                f"comparison_{name}",
                MarlSpreadStudy(
                    spec.runs, spec.levels, spec.detection, basis, uncertainty=spec.uncertainty
                ),
                sub,
            ),
        ]
    paper_eta = tuple(
        RunConfig(
            level=lvl, strategic="milp", capacity=c, eta_mode="paper", uncertainty=spec.uncertainty
        )
        for lvl in spec.levels
        for c in (1, 4, 7, 8)
    )
    studies += [
        (
            "sensitivity",
            GridStudy(
                tuple(sensitivity_configs(spec)), spec.runs, "sensitivity.csv", "ETA sensitivity"
            ),
            "",
        ),
        (
            "sensitivity",
            GridStudy(paper_eta, spec.runs, "dcb_paper_eta.csv", "DCB delays, authors' ETAs"),
            "",
        ),
        (
            "policies",
            GridStudy(tuple(policy_configs(spec)), spec.runs, "policies.csv", "shipped policies"),
            "",
        ),
        ("frontier", frontier_study(spec, figures), ""),
    ]
    if spec.city:
        studies.append(("city", city_study(spec, figures), CITY_FOLDER))
    return studies


def city_study(spec: ReproduceSpec, figures: Path) -> SweepStudy:
    """The city study: each run a day of the city's OD model, planned by the DCB heuristic
    (the MILP takes about 90 s per city day; the heuristic 0.1 s, within 0.5 % of its bound)."""
    return SweepStudy(
        spec.city_capacities,
        spec.tacticals,
        spec.runs,
        "high",
        spec.detection,
        spec.model,
        BASES["default"],
        figure=figures / "capacity_sweep_city.png",
        name="city sweep",
        uncertainty=spec.uncertainty,
        scenario=CITY_SCENARIO,
        generator="od",
        strategic="heuristic",
    )


def _run_all(
    ctx: StudyContext,
    studies: list[tuple[str, Study, str]],
    mac: MacModel,
    out: Path,
    timings: dict[str, float],
) -> None:
    for key, study, sub in studies:
        folder = out / sub if sub else out
        folder.mkdir(parents=True, exist_ok=True)
        t = time.perf_counter()
        study.run(ctx, mac, folder)
        timings[key] = timings.get(key, 0.0) + time.perf_counter() - t


def run_reproduction(
    ctx: StudyContext, spec: ReproduceSpec, out: Path, training_logs: dict[str, Path] | None = None
) -> dict[str, Any]:
    """Run every study into ``out``; return (and save as ``reproduce.json``) what was done."""
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}

    _run_all(ctx, pmac_studies(spec), MacModel(), out, timings)
    mac = MacModel(tuple(measured_p_values(out / "pmac.json").values()))
    if spec.p_mac is not None:
        mac = mac.with_p(
            parse_p_mac(spec.p_mac, BASES["default"], "icm-paper-v1"), BASES["default"]
        )
    write_json(out / "p_mac.json", mac.config())
    _run_all(ctx, reproduction_studies(spec, figures), mac, out, timings)

    t = time.perf_counter()
    speed = run_speed_curves(out / "speed", ctx.seed, 0, "high", 8, spec.detection, spec.model)
    speed.replace(figures / "speed_curves.png")
    dcb_figures(figures, ctx.seed)
    learning_figures(figures, training_logs)
    timings["figures"] = time.perf_counter() - t

    from deconflict.rl.inference import resolve_model

    model = resolve_model(spec.model)
    train = model_training(model)
    meta = {
        "spec": asdict(spec),
        "seed": ctx.seed,
        "chunk": ctx.chunk,
        "backend": type(ctx.backend).__name__,
        "workers": ctx.backend.workers,
        "model": str(model) if spec.model else f"shipped ({model.name})",
        "model_sha256": file_sha256(model),
        "model_training": train,
        "shipped_policies": shipped_policy_training(),
        "timings_s": timings,
        "computed_runs": ctx.computed_runs,
        "reused_runs": ctx.reused_runs,
        "failed_tasks": len(ctx.failures),
    }
    meta["invocations"] = previous_invocations(out / "reproduce.json") + [
        {
            "wall_s": sum(timings.values()),
            "computed_runs": ctx.computed_runs,
            "workers": ctx.backend.workers,
        }
    ]
    write_json(out / "reproduce.json", meta)
    return meta

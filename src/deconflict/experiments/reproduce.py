"""``deconflict reproduce``: every study of SPEC §6 into one folder, then ``report.md``.

All studies share one :class:`EpisodeStore` (``<out>/episodes.csv``), so a
configuration that two studies need is simulated once, and running the same
command again after an interruption resumes where it stopped.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from deconflict.experiments.config import RunConfig
from deconflict.experiments.paper import LEVELS
from deconflict.experiments.rundir import file_sha256, write_json
from deconflict.experiments.studies import (
    COMPARISON_ROWS,
    StudyContext,
    comparison_table,
    config_summary,
    run_comparison,
    run_pmac,
    run_speed_curves,
    sweep_configs,
    sweep_table,
    tls_capacities,
)
from deconflict.metrics.basis import (
    BASES,
    TLS_MAC_PER_100K_FH,
    MacModel,
    measured_p_values,
    parse_p_mac,
)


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
    quick: bool = False

    @classmethod
    def quick_spec(cls, **kw: Any) -> ReproduceSpec:
        """The same pipeline with 4 runs per configuration and 40 for P(MAC|NMAC)."""
        return cls(runs=4, pmac_runs=40, quick=True, **kw)


def sensitivity_configs(spec: ReproduceSpec) -> list[RunConfig]:
    """No tactical method under MILP DCB with geometric ETAs and with the authors' fixed ETAs,
    plus the two DCB+tactical rows of the comparison with the authors' ETAs."""
    configs = []
    for eta in ("geometry", "paper"):
        for c in spec.sensitivity_capacities:
            configs.append(RunConfig(strategic="milp", capacity=c, eta_mode=eta))
        configs.append(RunConfig(strategic="milp", capacity=4, tactical="rule", eta_mode=eta))
        configs.append(
            RunConfig(
                strategic="milp",
                capacity=7,
                tactical="marl",
                eta_mode=eta,
                detection=spec.detection,
                model=spec.model,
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
                )
            )
    return configs


def marl_spread_configs(spec: ReproduceSpec, on_mac: str) -> list[RunConfig]:
    """The comparison's MARL rows with every shipped policy (three training seeds of the
    paper's way among them), at every level; the default policy as ``model=None``, so its
    episodes are shared with the comparison."""
    from deconflict.rl.inference import SHIPPED_MODELS

    configs = []
    for level in spec.levels:
        for _, fields in COMPARISON_ROWS:
            if fields.get("tactical") != "marl":
                continue
            for k, name in enumerate(SHIPPED_MODELS):
                configs.append(
                    RunConfig(
                        level=level,
                        detection=spec.detection,
                        on_mac=on_mac,
                        model=None if k == 0 else name,
                        **fields,
                    )
                )
    return configs


SPREAD_METRICS = ("mac_est_per_100k_fh", "lowc_per_fh", "airborne_delay_s", "alerts_per_flight")
"""Metrics whose spread over the shipped policies is tabulated."""


def marl_spread(summary: pd.DataFrame) -> pd.DataFrame:
    """Per (level, method): the number of policies, min / median / max of each metric of
    :data:`SPREAD_METRICS` over them, and how many policies meet, fail or leave undecided the
    TLS."""
    from deconflict.rl.inference import SHIPPED_MODELS

    rows = []
    for (level, method), group in summary.groupby(["level", "method"], sort=False):
        row: dict[str, Any] = {
            "basis": group["basis"].iloc[0],
            "level": level,
            "method": method,
            "policies": len(group),
            "models": " ".join(
                str(m) if isinstance(m, str) else SHIPPED_MODELS[0] for m in group["model"]
            ),
        }
        for metric in SPREAD_METRICS:
            values = group[metric].astype(float)
            row[f"{metric}_min"] = values.min()
            row[f"{metric}_median"] = values.median()
            row[f"{metric}_max"] = values.max()
        for verdict in ("meets", "fails", "undecided"):
            row[f"tls_{verdict}"] = int((group["tls_verdict"] == verdict).sum())
        rows.append(row)
    return pd.DataFrame(rows)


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
    }


def run_reproduction(
    ctx: StudyContext, spec: ReproduceSpec, out: Path, training_logs: dict[str, Path] | None = None
) -> dict[str, Any]:
    """Run every study into ``out``; return (and save as ``reproduce.json``) what was done."""
    from deconflict.plots.studies import capacity_sweep_figure, comparison_figure

    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}

    t = time.perf_counter()
    pmac = run_pmac(ctx, spec.pmac_runs)
    write_json(out / "pmac.json", pmac)
    # the paper basis' settings (follower deleted at a MAC), for the 1 s-basis comparison
    if "paper" in spec.bases:
        write_json(out / "pmac_paper.json", run_pmac(ctx, spec.pmac_runs, on_mac="remove-follower"))
    timings["pmac"] = time.perf_counter() - t
    mac = MacModel(tuple(measured_p_values(out / "pmac.json").values()))
    if spec.p_mac is not None:
        mac = mac.with_p(
            parse_p_mac(spec.p_mac, BASES["default"], "icm-paper-v1"), BASES["default"]
        )
    write_json(out / "p_mac.json", mac.config())

    for basis in (BASES[name] for name in spec.bases):
        folder = out if basis.name == "default" else out / "paper_basis"
        folder.mkdir(parents=True, exist_ok=True)
        t = time.perf_counter()
        configs = sweep_configs(
            spec.capacities,
            spec.tacticals,
            "high",
            detection=spec.detection,
            model=spec.model,
            on_mac=basis.on_mac,
        )
        episodes = ctx.episodes(configs, spec.runs, f"capacity sweep ({basis.name})")
        sweep = config_summary(episodes, configs, mac, basis)
        timings[f"capacity_sweep_{basis.name}"] = time.perf_counter() - t
        table = sweep_table(sweep)
        table.to_csv(folder / "capacity_sweep.csv", index=False)
        tls_capacities(sweep).to_csv(folder / "tls.csv", index=False)
        capacity_sweep_figure(
            table,
            TLS_MAC_PER_100K_FH,
            f"high demand, {spec.runs} runs per point, {basis.name} basis, P(MAC|NMAC) = "
            f"{mac.require(basis).value:.4g}",
        ).savefig(figures / f"capacity_sweep{'' if folder == out else '_paper_basis'}.png", dpi=130)

        t = time.perf_counter()
        comparison = run_comparison(
            ctx, spec.runs, spec.levels, mac, spec.detection, spec.model, basis
        )
        comparison.to_csv(folder / "comparison_summary.csv", index=False)
        comparison_table(comparison).to_csv(folder / "comparison.csv", index=False)
        configs = marl_spread_configs(spec, basis.on_mac)
        episodes = ctx.episodes(configs, spec.runs, f"MARL spread over policies ({basis.name})")
        per_policy = config_summary(episodes, configs, mac, basis)
        per_policy.to_csv(folder / "marl_policies.csv", index=False)
        marl_spread(per_policy).to_csv(folder / "marl_spread.csv", index=False)
        timings[f"comparison_{basis.name}"] = time.perf_counter() - t
        if folder == out:
            comparison_figure(comparison, [m for m, _ in COMPARISON_ROWS], spec.levels).savefig(
                figures / "comparison.png", dpi=130
            )

    t = time.perf_counter()
    configs = sensitivity_configs(spec)
    episodes = ctx.episodes(configs, spec.runs, "ETA sensitivity")
    config_summary(episodes, configs, mac).to_csv(out / "sensitivity.csv", index=False)
    paper_eta = [
        RunConfig(level=lvl, strategic="milp", capacity=c, eta_mode="paper")
        for lvl in spec.levels
        for c in (1, 4, 7, 8)
    ]
    episodes = ctx.episodes(paper_eta, spec.runs, "DCB delays, authors' ETAs")
    config_summary(episodes, paper_eta, mac).to_csv(out / "dcb_paper_eta.csv", index=False)
    timings["sensitivity"] = time.perf_counter() - t

    t = time.perf_counter()
    configs = policy_configs(spec)
    episodes = ctx.episodes(configs, spec.runs, "shipped policies")
    config_summary(episodes, configs, mac).to_csv(out / "policies.csv", index=False)
    timings["policies"] = time.perf_counter() - t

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


def dcb_figures(figures: Path, seed: int) -> None:
    """The paper's Figure 4: demand per window before and after MILP DCB (run 0, high, C=4)."""
    import numpy as np

    from deconflict.airspace import load_scenario
    from deconflict.demand.schedule import DEMAND_LEVELS_S
    from deconflict.experiments.montecarlo import DemandSpec, episode_seeds
    from deconflict.plots.dcb import dcb_figure
    from deconflict.strategic import StrategicOptions, make_planner
    from deconflict.strategic.table import plan_table, resource_capacities

    network = load_scenario("icm-paper-v1")
    rng = np.random.default_rng(episode_seeds(seed, 1)[0])
    schedule = DemandSpec(interval_s=DEMAND_LEVELS_S["high"]).draw(network, rng)
    options = StrategicOptions(capacity=4)
    plan = make_planner("milp", options)(schedule, network)
    table = plan_table(schedule, network, plan, options)
    fig = dcb_figure(table, resource_capacities(network, options), options.window_s)
    fig.savefig(figures / "dcb_demand.png", dpi=120)


def learning_figures(figures: Path, training_logs: dict[str, Path] | None) -> None:
    """Learning curves of the shipped policies' training (and of any training runs given)."""
    from importlib import resources

    from deconflict.plots.learning import learning_figure
    from deconflict.rl.inference import SHIPPED_MODELS

    logs = {}
    for name in SHIPPED_MODELS:
        shipped = resources.files("deconflict.rl") / "models" / f"{name}.log.csv"
        with resources.as_file(shipped) as path:
            logs[f"shipped {name}"] = pd.read_csv(path)
    for name, path in (training_logs or {}).items():
        logs[name] = pd.read_csv(path)
    learning_figure(logs).savefig(figures / "learning_curves.png", dpi=120)

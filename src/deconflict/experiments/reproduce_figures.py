"""The figures of ``deconflict reproduce`` that no study table holds: the DCB demand figure
(one schedule planned afresh) and the learning curves (the shipped policies' training logs,
and any training runs given)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from deconflict.experiments.rundir import save_figure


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
    save_figure(fig, figures / "dcb_demand.png", dpi=120)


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
    save_figure(learning_figure(logs), figures / "learning_curves.png", dpi=120)

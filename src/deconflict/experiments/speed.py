"""The speed-curve study (the paper's Figure 8): one run recorded per method, then drawn."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from deconflict.experiments.config import RunConfig

# --------------------------------------------------------------------------- speed curves


SPEED_METHODS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("rule", {"tactical": "rule"}),
    ("rule-paper", {"tactical": "rule", "rule_preset": "paper"}),
    ("marl", {"tactical": "marl"}),
)
"""Runs of the speed-curve figure: rule-based (our hold band), the authors' single-boundary
rule (it oscillates, as the paper shows) and MARL — same demand, no DCB."""


def run_speed_curves(
    out_dir: Path,
    seed: int = 0,
    run: int = 0,
    level: str = "high",
    aircraft: int = 8,
    detection: str = "forward",
    model: str | None = None,
) -> Path:
    """Record run ``run`` once per method of :data:`SPEED_METHODS` and draw the speed curves.

    Each recording is a run directory like ``deconflict simulate --trajectories``
    writes (``out_dir/<method>/``), so ``deconflict replay`` and ``plot
    speed-curves`` work on it too. Returns the figure's path.
    """
    from deconflict.experiments.montecarlo import iter_batches
    from deconflict.experiments.rundir import save_batch, save_figure, write_json
    from deconflict.plots.recorded import load_recorded_episode
    from deconflict.plots.speed import speed_figure

    records = []
    for name, fields in SPEED_METHODS:
        marl = fields.get("tactical") == "marl"
        config = RunConfig(
            level=level,
            detection=detection,
            record_trajectories=True,
            model=model if marl else None,
            **fields,
        )
        run_dir = Path(out_dir) / name
        if run_dir.exists():
            for old in run_dir.glob("*.csv"):
                old.unlink()
        run_dir.mkdir(parents=True, exist_ok=True)
        spec = config.spec(1, seed, first_run=run)
        write_json(
            run_dir / "config.json",
            {
                "scenario": spec.network.name,
                "scenario_source": config.scenario,
                "tactical": {
                    "method": config.tactical,
                    "preset": config.rule_preset,
                    "detection": config.detection,
                    "model": config.model,
                },
                "strategic": {"method": config.strategic, "capacity": config.capacity},
                "sim": dataclasses.asdict(spec.sim),
                "level": level,
                "runs": run + 1,
                "seed": seed,
            },
        )
        for batch in iter_batches(spec):
            save_batch(run_dir, batch)
        records.append(load_recorded_episode(run_dir, run))
    fig, _ = speed_figure(records, aircraft)
    path = Path(out_dir) / "speed_curves.png"
    save_figure(fig, path, dpi=120)
    return path

"""Summary of ``PREREGISTERED-entropy.md`` (run in this folder).

    python summary.py table > summary.csv
    python summary.py figure ../../../../learning-curves/w20k-entropy.png

Reads every ``seed-N/`` here (a run with the entropy schedule, without its models), its
``curve-sN.csv`` (its kept updates flown on the 270 fresh tables of root seed 80000), ``chain.log``
(the runner's log), and the raw recipe's runs of the same seeds (``../seed-N/`` and
``../noise/curve-sN.csv``, flown on the same 270 tables).

``table``: one row per seed run, raw recipe beside schedule: the no-collapse rule
(``rl.stability.stability``) on the run's own 54 selection tables and on the 270 fresh tables,
the held-out numbers of ``heldout.json`` (10 tables per condition), the mean entropy and
slow-down share of the last 125 updates, the wall time, and the three pre-registered tests
(``own_rule``, ``fresh_rule``, ``guard``).

``figure``: per seed, the raw and the scheduled run's 270-table curves, one panel each.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pandas as pd

HERE = Path(__file__).resolve().parent
W20K = HERE.parent
LATE = 125
"""The last updates whose entropy and slow-down share are averaged."""
GUARD = 0.2
"""Largest held-out no-DCB risk ratio on ``icm-paper-v1`` at high demand the guard allows."""


def _load(name: str, path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


runs = _load("w20k_summary", W20K / "summary.py")
noise = _load("noise_summary", W20K / "noise" / "summary.py")


def late(folder: Path) -> dict[str, float]:
    log = pd.read_csv(folder / "log.csv").tail(LATE)
    return {"entropy": log["entropy"].mean(), "slow_share": log["action_slow"].mean()}


def seed_row(seed: int, wall: dict[int, float], raw_wall: dict[int, float]) -> dict[str, object]:
    row: dict[str, object] = {"seed": seed}
    for name, folder, curves, walls in (
        ("raw", W20K, W20K / "noise", raw_wall),
        ("ent", HERE, HERE, wall),
    ):
        held = runs.seed_row(folder / f"seed-{seed}", walls)
        _, both = noise.curve(curves / f"curve-s{seed}.csv", folder)
        sel = noise.rule(both, "eval_nmac_per_fh", "sel54")
        fresh = noise.rule(both, "fresh", "fresh270")
        part = {
            **{k: sel[f"sel54_{k}"] for k in ("best_nmac_per_fh", "best_at_update")},
            "sel54_ratio": sel["sel54_ratio_after_best"],
            "sel54_keeps_rule": sel["sel54_keeps_rule"],
            "fresh270_best": fresh["fresh270_best_nmac_per_fh"],
            "fresh270_best_at_update": fresh["fresh270_best_at_update"],
            "fresh270_max_after_at_update": fresh["fresh270_max_after_at_update"],
            "fresh270_ratio": fresh["fresh270_ratio_after_best"],
            "fresh270_keeps_rule": fresh["fresh270_keeps_rule"],
            "heldout_c7_high_mac_est": held["heldout_c7_high_mac_est"],
            "heldout_c7_high_verdict": held["heldout_c7_high_verdict"],
            "heldout_no_dcb_risk_ratio": held["heldout_icm_high_no_dcb_risk_ratio"],
            "heldout_conditions_failing": held["heldout_conditions_failing"],
            **late(folder / f"seed-{seed}"),
            "train_wall_s": held["train_wall_s"],
        }
        row.update({f"{name}_{k}": v for k, v in part.items()})
    row["guard"] = bool(row["ent_heldout_no_dcb_risk_ratio"] <= GUARD)  # type: ignore[operator]
    return row


def table() -> pd.DataFrame:
    wall = runs.walls(HERE / "chain.log")
    raw_wall = runs.walls(W20K / "runs.log")
    seeds = sorted(int(p.name.split("-")[1]) for p in HERE.glob("seed-[0-9]"))
    return pd.DataFrame([seed_row(seed, wall, raw_wall) for seed in seeds])


def figure(out: Path) -> None:
    seeds = sorted(int(p.name.split("-")[1]) for p in HERE.glob("seed-[0-9]"))
    fig, axes = noise.panels(len(seeds))
    for ax, seed in zip(axes, seeds, strict=True):
        for label, folder, curves in (
            ("constant entropy weight 3e-3", W20K, W20K / "noise"),
            ("3e-3 falling to 3e-4", HERE, HERE),
        ):
            _, both = noise.curve(curves / f"curve-s{seed}.csv", folder)
            ax.plot(both["update"], both["fresh"], label=label)
        ax.set_yscale("log")
        ax.set_ylabel(f"seed {seed}\nNMAC/fh")
    axes[0].set_title("Greedy NMAC/fh on the same 270 fresh tables (root seed 80000)", fontsize=9)
    noise.save(fig, axes, out)


def main() -> None:
    what = sys.argv[1]
    if what == "table":
        table().to_csv(sys.stdout, index=False)
    elif what == "figure":
        figure(Path(sys.argv[2]))
    else:
        raise SystemExit(f"unknown summary '{what}': use table or figure")


if __name__ == "__main__":
    main()

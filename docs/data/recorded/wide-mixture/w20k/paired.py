"""A remedy's 20k runs beside the raw recipe's, seed by seed (run in this folder).

    python paired.py table ent > ent/summary.csv      # PREREGISTERED-entropy.md
    python paired.py table ema > ema/summary.csv      # PREREGISTERED-ema20k.md
    python paired.py figure ../../../../learning-curves/w20k-remedies.png ent ema
    python paired.py table kl > kl/summary.csv        # PREREGISTERED-kl.md
    python paired.py table clip > clip/summary.csv    # PREREGISTERED-clip.md
    python paired.py figure ../../../../learning-curves/w20k-step.png kl clip

A STUDY folder holds every run as ``seed-N/`` (without its models), ``curve-sN.csv`` (its kept
updates flown on the 270 fresh tables of root seed 80000) and ``chain.log`` (the runner's log).
The raw recipe's runs of the same seeds are ``seed-N/`` here and ``noise/curve-sN.csv``, flown on
the same 270 tables.

``table``: one row per seed the study ran, raw (``raw_``) beside the remedy (``STUDY_``): the
no-collapse rule (``rl.stability.stability``) on the run's own 54 selection tables and on the
270 fresh tables, the fresh NMAC/fh of the update ``best.pt`` holds (``chosen_fresh270``), the
held-out numbers of ``heldout.json`` (10 tables per condition), the mean entropy and slow-down
share of the last 125 updates, the wall time; whether every training column of the remedy's
``log.csv`` equals the raw run's (``same_training``), and the registered guard (``guard``): the
held-out no-DCB risk ratio on ``icm-paper-v1`` at high demand at most 0.2 (``guard_no_dcb``),
and for the studies of :data:`BEST_PT_GUARD` also ``best.pt`` on the fresh tables within its
bound of the raw one's (``guard_best_pt``).

``figure``: per seed, the raw and each study's 270-table curves, one panel each.
"""

from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path
from types import SimpleNamespace

import pandas as pd

W20K = Path(__file__).resolve().parent
LABELS = {
    "ent": "entropy weight 3e-3 falling to 3e-4",
    "ema": "moving average 0.98 (selection)",
    "kl": "adaptive step size, KL target 1.5e-3 falling to 1.5e-5",
    "clip": "clip range 0.2 annealed to 0 with the step size",
}
"""Legend of each study's curve in the figure."""
LATE = 125
"""The last updates whose entropy and slow-down share are averaged."""
GUARD = 0.2
"""Largest held-out no-DCB risk ratio on ``icm-paper-v1`` at high demand the guard allows."""
BEST_PT_GUARD = {"kl": 1.5, "clip": 1.5}
"""Studies whose registered guard also bounds ``best.pt``'s NMAC/fh on the 270 fresh tables:
at most this many times the raw run's ``best.pt`` (``PREREGISTERED-kl.md``, ``-clip.md``)."""


# the two summaries this one builds on (scripts, not a package; their ``main`` does not run)
runs = SimpleNamespace(**runpy.run_path(str(W20K / "summary.py")))
noise = SimpleNamespace(**runpy.run_path(str(W20K / "noise" / "summary.py")))


def late(folder: Path) -> dict[str, float]:
    log = pd.read_csv(folder / "log.csv").tail(LATE)
    return {"entropy": log["entropy"].mean(), "slow_share": log["action_slow"].mean()}


def same_training(folder: Path, seed: int) -> bool:
    """Whether every training column of ``folder``'s run of ``seed`` is the raw run's."""
    a = pd.read_csv(folder / f"seed-{seed}" / "log.csv")
    b = pd.read_csv(W20K / f"seed-{seed}" / "log.csv")
    cols = [c for c in b.columns if not c.startswith("eval_") and c != "best_score"]
    return a.shape == b.shape and a[cols].equals(b[cols])


def chosen_fresh(run: Path, both: pd.DataFrame) -> float:
    """The fresh-table NMAC/fh of the update ``run`` kept as ``best.pt`` (``heldout.json``
    counts the updates done, ``both`` numbers them as ``log.csv`` does)."""
    held = json.loads((run / "heldout.json").read_text(encoding="utf-8"))
    return float(both.loc[both["update"] == held["chosen_after_updates"] - 1, "fresh"].iloc[0])


def seed_row(study: str, seed: int) -> dict[str, object]:
    row: dict[str, object] = {"seed": seed}
    here = W20K / study
    for name, folder, curves, walls in (
        ("raw", W20K, W20K / "noise", runs.walls(W20K / "runs.log")),
        (study, here, here, runs.walls(here / "chain.log")),
    ):
        held = runs.seed_row(folder / f"seed-{seed}", walls)
        _, both = noise.curve(curves / f"curve-s{seed}.csv", folder)
        sel = noise.rule(both, "eval_nmac_per_fh", "sel54")
        fresh = noise.rule(both, "fresh", "fresh270")
        part = {
            **{k: sel[f"sel54_{k}"] for k in ("best_nmac_per_fh", "best_at_update")},
            "sel54_ratio": sel["sel54_ratio_after_best"],
            "sel54_keeps_rule": sel["sel54_keeps_rule"],
            # best.pt flown on the 270 fresh ones: the update of the lowest selection *score*
            # (NMAC/fh + 1e-3 LoWC/fh), which need not be that of the lowest NMAC/fh
            "chosen_fresh270": chosen_fresh(folder / f"seed-{seed}", both),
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
    row["same_training"] = same_training(here, seed)
    no_dcb = bool(row[f"{study}_heldout_no_dcb_risk_ratio"] <= GUARD)  # type: ignore[operator]
    row["guard_no_dcb"] = no_dcb
    if study in BEST_PT_GUARD:
        limit = BEST_PT_GUARD[study] * row["raw_chosen_fresh270"]  # type: ignore[operator]
        row["guard_best_pt"] = bool(row[f"{study}_chosen_fresh270"] <= limit)  # type: ignore[operator]
        row["guard"] = no_dcb and row["guard_best_pt"]
    else:
        row["guard"] = no_dcb
    return row


def seeds_of(study: str) -> list[int]:
    return sorted(int(p.name.split("-")[1]) for p in (W20K / study).glob("seed-[0-9]"))


def table(study: str) -> pd.DataFrame:
    return pd.DataFrame([seed_row(study, seed) for seed in seeds_of(study)])


def figure(out: Path, studies: list[str]) -> None:
    seeds = sorted({seed for study in studies for seed in seeds_of(study)})
    fig, axes = noise.panels(len(seeds))
    for ax, seed in zip(axes, seeds, strict=True):
        lines = [("raw recipe (constant entropy weight, no average)", W20K, W20K / "noise", 0)]
        lines += [
            (LABELS[s], W20K / s, W20K / s, k + 1)
            for k, s in enumerate(studies)
            if seed in seeds_of(s)
        ]
        for label, folder, curves, colour in lines:  # one colour per study in every panel
            _, both = noise.curve(curves / f"curve-s{seed}.csv", folder)
            ax.plot(both["update"], both["fresh"], label=label, color=f"C{colour}")
        ax.set_yscale("log")
        ax.set_ylabel(f"seed {seed}\nNMAC/fh")
    axes[0].set_title("Greedy NMAC/fh on the same 270 fresh tables (root seed 80000)", fontsize=9)
    noise.save(fig, axes, out)


def main() -> None:
    what = sys.argv[1]
    if what == "table":
        table(sys.argv[2]).to_csv(sys.stdout, index=False)
    elif what == "figure":
        figure(Path(sys.argv[2]), sys.argv[3:])
    else:
        raise SystemExit(f"unknown summary '{what}': use table or figure")


if __name__ == "__main__":
    main()

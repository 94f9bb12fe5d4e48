"""The moving average with a 270-table selection set (``../../PREREGISTERED-ema270.md``; run
from the repository root, as ``chain.sh`` does, or with this folder's path).

    python study.py rebuild N OUT     # seeds 0-3: the run folder the command would have written
    python study.py table > summary.csv
    python study.py table ../ema95 > ../ema95/summary.csv   # PREREGISTERED-ema95.md
    python study.py figure ../../../../../learning-curves/w20k-ema270.png

``rebuild``: the recorded average run of seed N (``/tmp/runs/ema-sN``, ``--ppo ema_decay=0.98``
and 54 selection tables) becomes the run ``--eval-episodes 270`` makes, which trains the same
(neither option changes training): its ``config.json`` with 270 selection tables, its
``log.csv`` with the ``eval_*`` columns that its kept models flew on that selection set
(``sel-sN.csv``) and ``best_score`` as the trainer keeps it, its ``timing.csv``, the kept
model of the first strictly lowest score as ``best.pt``, and ``heldout.json`` from the
trainer's own ``write_heldout``. ``seed-N/`` here keeps those files but the models.

``table``: one row per seed: the rule on its own 270 selection tables (``heldout.json`` →
``stability``) and on the 270 fresh tables of root 80000, the stricter running reading (over
the run's second half), the held-out numbers of ``best.pt``, its NMAC/fh on root 80000 beside
the raw run's ``best.pt``'s, and the pre-registration's guard by its words (``guard``) and by
its numbers (``guard_as_written``; they differ for seeds 1 and 4, see its correction); and
(not in the pre-registration, deciding nothing; NaN for a run of another length) the median
ratio of the average's root-80000 NMAC/fh to the raw weights' at the same update over updates
450-590.

``figure``: per seed, the average's curve on its own 270 selection tables beside the average's
and the raw run's curves on the 270 fresh tables of root 80000.
"""

from __future__ import annotations

import json
import re
import runpy
import shutil
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
W20K = HERE.parent
SELECTION_TABLES = 270
"""``--eval-episodes`` of the study (10 tables of each of the 27 conditions)."""
RAW_BEST_FRESH_AS_WRITTEN = {0: 0.211, 1: 0.394, 2: 0.225, 3: 0.218, 4: 0.185}
"""The raw runs' ``best.pt`` on root 80000 as the pre-registration's numbers state it; those of
seeds 1 and 4 are another update's (its correction): :func:`raw_best_fresh` is ``best.pt``'s."""
GUARD_RATIO, GUARD_NO_DCB = 1.5, 0.2
"""The guard: ``best.pt`` on root 80000 at most this many times the raw one's, and the
held-out no-DCB risk ratio at high demand on ``icm-paper-v1`` at most this."""
GAP = (450, 590)
"""Updates over which the average's root-80000 curve is compared with the raw run's."""
EVAL = ["eval_nmac_per_fh", "eval_lowc_per_fh", "eval_airborne_delay_s", "eval_score"]

runs = SimpleNamespace(**runpy.run_path(str(W20K / "summary.py")))
noise = SimpleNamespace(**runpy.run_path(str(W20K / "noise" / "summary.py")))


def raw_best_fresh(seed: int) -> float:
    """The root-80000 NMAC/fh of the update the raw run of ``seed`` kept as ``best.pt``."""
    held = json.loads((W20K / f"seed-{seed}" / "heldout.json").read_text(encoding="utf-8"))
    fresh = pd.read_csv(W20K / "noise" / f"curve-s{seed}.csv")  # a model's update count
    row = fresh["update"] == held["chosen_after_updates"]
    return float(fresh.loc[row, "eval_nmac_per_fh"].iloc[0])


def rebuilt_log(log: pd.DataFrame, flown: pd.DataFrame) -> pd.DataFrame:
    """``log`` with the ``eval_*`` columns of ``flown`` (one row per evaluated update) and
    ``best_score`` as ``Trainer`` keeps it (the lowest score so far, first strictly lower)."""
    flown = flown.assign(update=flown["update"] - 1).set_index("update")  # the log's numbering
    evaluated = log["eval_score"].notna()
    if sorted(log.loc[evaluated, "update"]) != sorted(flown.index):
        raise SystemExit("the flown updates are not the log's evaluated updates")
    out = log.copy()
    for column in EVAL:
        out.loc[evaluated, column] = flown.loc[out.loc[evaluated, "update"], column].to_numpy()
    out["best_score"] = out["eval_score"].fillna(float("inf")).cummin()
    return out


def rebuild(seed: int, out: Path) -> None:
    from deconflict.airspace import load_scenario
    from deconflict.rl.heldout import write_heldout
    from deconflict.rl.train_config import TrainConfig
    from deconflict.rl.train_folder import config_text

    source = Path(f"/tmp/runs/ema-s{seed}")
    train = json.loads((source / "config.json").read_text(encoding="utf-8"))["train"]
    train["eval_episodes"] = SELECTION_TABLES
    cfg = TrainConfig.from_json(train)
    out.mkdir(parents=True, exist_ok=False)
    (out / "config.json").write_text(config_text(cfg.to_json(), cfg.table_sets()))
    log = rebuilt_log(pd.read_csv(source / "log.csv"), pd.read_csv(HERE / f"sel-s{seed}.csv"))
    log.to_csv(out / "log.csv", index=False)
    shutil.copyfile(source / "timing.csv", out / "timing.csv")  # the same training's timing
    evals = log[log["eval_score"].notna()]
    chosen = int(evals.loc[evals["eval_score"].idxmin(), "update"])  # idxmin: the first lowest
    shutil.copyfile(source / "evaluated" / f"update-{chosen:05d}.pt", out / "best.pt")
    scenario = cfg.mixture[0].scenario if cfg.mixture else cfg.scenario
    write_heldout(out, cfg, load_scenario(scenario), float(log["best_score"].iloc[-1]))


def running_ratio(both: pd.DataFrame, column: str, late_from: int) -> float:
    """Largest value over the best before it, over updates from ``late_from`` on (the run's
    second half: update 312 of a 20k run)."""
    values = both[column].to_numpy(dtype=float)
    before = np.minimum.accumulate(values)[:-1]
    ratio = values[1:] / before
    return float(ratio[both["update"].to_numpy()[1:] >= late_from].max())


def train_walls(study: Path) -> dict[int, float]:
    """Wall time of each ``train`` command in ``study``'s ``chain*.log`` [s] (this study's
    lines read ``seed N train rc 0 wall S``, ``../ema95``'s ``seed N rc 0 wall S``;
    ``../ema30k`` has a second log, ``chain-rest.log``, for the seeds of its addendum)."""
    text = "".join(p.read_text(encoding="utf-8") for p in sorted(study.glob("chain*.log")))
    return {int(n): float(w) for n, w in re.findall(r"seed (\d+) (?:train )?rc 0 wall (\d+)", text)}


def fresh_curve(study: Path, seed: int) -> Path:
    """A seed's kept models flown on root 80000: the study's own flight, or (this study's
    rebuilt seeds 0-3) the average runs' flight of the same models."""
    own = study / f"curve-s{seed}.csv"
    return own if own.is_file() else W20K / "ema" / f"curve-s{seed}.csv"


def seed_row(seed: int, study: Path = HERE) -> dict[str, Any]:
    folder = study / f"seed-{seed}"
    held = json.loads((folder / "heldout.json").read_text(encoding="utf-8"))
    rule = held["stability"]
    log = pd.read_csv(folder / "log.csv")
    _, both = noise.curve(fresh_curve(study, seed), study)
    fresh = noise.rule(both, "fresh", "fresh270")
    chosen = int(held["chosen_after_updates"]) - 1  # log.csv's numbering (its row's update)
    chosen_fresh = float(both.loc[both["update"] == chosen, "fresh"].iloc[0])
    row = runs.seed_row(folder, train_walls(study))
    made_by = "command" if (folder / "manifest.json").is_file() else "rebuilt"
    evals = log[log["eval_nmac_per_fh"].notna()]
    out: dict[str, Any] = {
        "seed": seed,
        "made_by": made_by,
        "sel270_best_nmac_per_fh": rule["best_nmac_per_fh"],
        "sel270_best_at_update": rule["best_at_update"],
        "sel270_best_is_last": bool(rule["best_at_update"] == int(evals["update"].iloc[-1])),
        "sel270_ratio": rule["ratio_after_best"],
        "sel270_keeps_rule": not rule["collapsed"],
        "sel270_running_ratio_late": running_ratio(evals, "eval_nmac_per_fh", len(log) // 2),
        "fresh270_ratio": fresh["fresh270_ratio_after_best"],
        "fresh270_keeps_rule": fresh["fresh270_keeps_rule"],
        "chosen_update": chosen,
        "chosen_fresh270": chosen_fresh,
        "raw_chosen_fresh270": raw_best_fresh(seed),
        "heldout_c7_high_mac_est": row["heldout_c7_high_mac_est"],
        "heldout_c7_high_verdict": row["heldout_c7_high_verdict"],
        "heldout_no_dcb_risk_ratio": row["heldout_icm_high_no_dcb_risk_ratio"],
        "heldout_conditions_failing": row["heldout_conditions_failing"],
        "train_wall_s": row["train_wall_s"],
    }
    _, raw = noise.curve(W20K / "noise" / f"curve-s{seed}.csv", W20K)
    pair = both.merge(raw[["update", "fresh"]], on="update", suffixes=("", "_raw"))
    pair = pair[pair["update"].between(*GAP)]
    same_length = len(log) == len(pd.read_csv(W20K / f"seed-{seed}" / "log.csv"))
    ratio = float((pair["fresh"] / pair["fresh_raw"]).median()) if same_length else float("nan")
    out["fresh270_average_over_raw_median"] = ratio  # NaN: a run of another length (ema30k)
    out["guard_best_pt"] = bool(chosen_fresh <= GUARD_RATIO * out["raw_chosen_fresh270"])
    written = GUARD_RATIO * RAW_BEST_FRESH_AS_WRITTEN[seed]
    out["guard_best_pt_as_written"] = bool(chosen_fresh <= written)
    out["guard_no_dcb"] = bool(out["heldout_no_dcb_risk_ratio"] <= GUARD_NO_DCB)
    out["guard"] = out["guard_best_pt"] and out["guard_no_dcb"]
    out["guard_as_written"] = out["guard_best_pt_as_written"] and out["guard_no_dcb"]
    return out


def seeds_of(study: Path) -> list[int]:
    return sorted(int(p.name.split("-")[1]) for p in study.glob("seed-[0-9]"))


def table(study: Path = HERE) -> pd.DataFrame:
    return pd.DataFrame([seed_row(seed, study) for seed in seeds_of(study)])


def figure(out: Path) -> None:
    seeds = seeds_of(HERE)
    fig, axes = noise.panels(len(seeds))
    for ax, seed in zip(axes, seeds, strict=True):
        _, raw = noise.curve(W20K / "noise" / f"curve-s{seed}.csv", W20K)
        _, both = noise.curve(fresh_curve(HERE, seed), HERE)
        ax.plot(raw["update"], raw["fresh"], color="C0", label="raw recipe, 270 fresh tables")
        ax.plot(both["update"], both["fresh"], color="C2", label="average 0.98, 270 fresh tables")
        own = "average 0.98, its own 270 selection tables"
        ax.plot(both["update"], both["eval_nmac_per_fh"], color="C3", ls="--", label=own)
        ax.set_yscale("log")
        ax.set_ylabel(f"seed {seed}\nNMAC/fh")
    axes[0].set_title("Greedy NMAC/fh of the kept updates (270 tables each)", fontsize=9)
    noise.save(fig, axes, out)


def main() -> None:
    what = sys.argv[1]
    if what == "rebuild":
        rebuild(int(sys.argv[2]), Path(sys.argv[3]))
    elif what == "table":  # this study, or another folder of the same layout (../ema95)
        table(Path(sys.argv[2]) if len(sys.argv) > 2 else HERE).to_csv(sys.stdout, index=False)
    elif what == "figure":
        figure(Path(sys.argv[2]))
    else:
        raise SystemExit(f"unknown step '{what}': use rebuild, table or figure")


if __name__ == "__main__":
    main()

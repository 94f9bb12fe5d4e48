"""Summarise the perturbation flights (``../../PREREGISTERED-perturb.md``).

    python summary.py [FIGURE.png]

Reads ``perturb-sN.csv`` beside this file and each seed's ``../seed-N/log.csv``; writes
``summary.csv`` (one row per seed, set and ε) and, given a path, the figure: each draw's NMAC/fh
over the model's own, against the mean KL of its ε, with the rule's factor 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
SEEDS = (0, 2, 3, 1)
LATE = slice(525, 625)  # the updates whose median approximate KL is "one late update"


def late_kl(seed: int) -> float:
    """Median logged approximate KL of the seed's updates 525–624."""
    log = pd.read_csv(HERE.parent / f"seed-{seed}" / "log.csv")
    return float(log["approx_kl"].iloc[LATE].median())


def seed_rows(seed: int) -> list[dict[str, object]]:
    """Rows of one seed: for each set and ε, the spread of the draws' NMAC/fh."""
    flights = pd.read_csv(HERE / f"perturb-s{seed}.csv")
    one = late_kl(seed)
    model = flights[flights["draw"] == -1]
    drawn = flights[flights["draw"] >= 0]
    kl = drawn.groupby("eps")["kl"].mean()
    matched = kl[kl <= one].index.max() if (kl <= one).any() else np.nan
    rows = []
    for root, part in drawn.groupby("root", sort=False):
        own = model[model["root"] == root]["eval_nmac_per_fh"]
        if own.nunique() != 1:
            raise SystemExit(f"seed {seed} {root}: the model's two flights differ: {list(own)}")
        for eps, g in part.groupby("eps"):
            v = g["eval_nmac_per_fh"].to_numpy()
            rows.append(
                {
                    "seed": seed,
                    "set": root,
                    "tables": int(g["tables"].iloc[0]),
                    "eps": eps,
                    "draws": len(v),
                    "mean_kl": float(g["kl"].mean()),
                    "mean_greedy_flips": float(g["greedy_flips"].mean()),
                    "late_update_kl": one,
                    "matched": eps == matched,
                    "model_nmac_per_fh": float(own.iloc[0]),
                    "draw_min": float(v.min()),
                    "draw_max": float(v.max()),
                    "max_over_min": float(v.max() / v.min()) if v.min() > 0 else np.inf,
                    "sd_log": float(np.log(v[v > 0]).std()),
                }
            )
    return rows


def figure(table: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, (root, label) in zip(
        axes, (("selection", "own 54 selection tables"), ("80000", "270 fresh tables")), strict=True
    ):
        for seed in SEEDS:
            flights = pd.read_csv(HERE / f"perturb-s{seed}.csv")
            f = flights[(flights["root"].astype(str) == root) & (flights["draw"] >= 0)]
            own = flights[(flights["root"].astype(str) == root) & (flights["draw"] == -1)]
            kl = f.groupby("eps")["kl"].transform("mean")
            ax.scatter(kl, f["eval_nmac_per_fh"] / own["eval_nmac_per_fh"].iloc[0], s=10,
                       alpha=0.6, label=f"seed {seed}")
            ax.axvline(late_kl(seed), color="grey", lw=0.6, ls=":")
        ax.axhline(2.0, color="k", lw=0.8, ls="--")
        ax.axhline(0.5, color="k", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("mean KL(π ‖ π′) of the perturbation (dotted: one late update)")
        ax.set_title(label)
    axes[0].set_ylabel("NMAC/fh of a perturbed policy / the policy's own")
    axes[0].legend(fontsize=8)
    fig.suptitle("Update 624 of the 20k recipe, perturbed 16 times at each size (dashed: ×2, ×½)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    table = pd.DataFrame([r for s in SEEDS for r in seed_rows(s)])
    table.to_csv(HERE / "summary.csv", index=False)
    at = table[table["matched"]]
    for root, g in at.groupby("set", sort=False):
        over = int((g["max_over_min"] > 2).sum())
        print(f"{root}: at the matched eps, {over} of {len(g)} seeds move by more than 2x")
    print(table.to_string(index=False))
    if len(sys.argv) > 1:
        figure(table, Path(sys.argv[1]))


if __name__ == "__main__":
    main()

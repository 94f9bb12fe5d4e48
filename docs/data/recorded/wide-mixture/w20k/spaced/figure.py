"""The figure of ``../../PREREGISTERED-spaced.md``: each ``ema30k`` seed's curve on the 270
fresh tables of root 80000, as the run planned them and spaced by 11 s at resources, with the
rule's line (twice the best, after the best) of each (from ``curves.csv``).

    python figure.py ../../../../../learning-curves/w20k-spaced.png
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

HERE = Path(__file__).resolve().parent


def main() -> None:
    curves = pd.read_csv(HERE / "curves.csv")
    fig, axes = plt.subplots(1, 5, figsize=(16, 3.4), sharey=True)
    for ax, (seed, c) in zip(axes, curves.groupby("seed"), strict=True):
        for column, colour, label in (
            ("standard", "tab:blue", "the paper's MILP plans"),
            ("spaced", "tab:orange", "MILP, 11 s spacing at resources"),
        ):
            ax.plot(c["update"], c[column], color=colour, lw=1.2, label=label)
            k = int(c[column].to_numpy().argmin())
            best = c[column].iloc[k]
            ax.hlines(2 * best, c["update"].iloc[k], c["update"].iloc[-1], colors=colour, ls=":")
        ax.set_yscale("log")
        ax.set_title(f"seed {seed}")
        ax.set_xlabel("update")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("NMAC/fh, 270 fresh tables")
    axes[0].legend(fontsize=7, loc="upper right")
    fig.suptitle("ema30k kept models on the same schedules, two plans (dotted: twice the best)")
    fig.tight_layout()
    fig.savefig(sys.argv[1], dpi=110)


if __name__ == "__main__":
    main()

"""Every remedy tried on the 20,000-episode recipe, one row each (run in this folder):

    python remedies.py > remedies.csv

The ablation table of issue 15 for the long runs. Each row reads a study's saved summary (the
raw recipe's ``summary.csv`` and ``noise/`` flights; ``STUDY/summary.csv`` for the others), so
every cell traces to a saved table:

- ``own-table rule``: seeds that keep the no-collapse rule on their own selection tables (the
  goal as the issue states it), of the seeds run;
- ``fresh-table rule``: the same on the 270 fresh tables of root 80000;
- ``best.pt on fresh / raw``: the fresh-table NMAC/fh of the update each seed's run kept as
  ``best.pt``, over the raw run's of the same seed (smallest and largest over the seeds run);
- ``no-DCB ratio``: the largest held-out no-DCB risk ratio at high demand on ``icm-paper-v1``;
- ``guard``: seeds that pass the study's registered guard (the no-DCB ratio at most 0.2 for
  ``ent`` and ``ema``; with ``best.pt`` within 1.5× of the raw one's for the later studies);
- ``outcome``: read off the two counts.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path
from types import SimpleNamespace

import pandas as pd

W20K = Path(__file__).resolve().parent
noise = SimpleNamespace(**runpy.run_path(str(W20K / "noise" / "summary.py")))
ema270 = SimpleNamespace(**runpy.run_path(str(W20K / "ema270" / "study.py")))  # raw_best_fresh

STUDIES = {
    # study: (pre-registration, options beyond the raw recipe, own selection tables)
    "ent": ("PREREGISTERED-entropy.md", "--ppo ent_coef_final=3e-4", 54),
    "ema": ("PREREGISTERED-ema20k.md", "--ppo ema_decay=0.98", 54),
    "kl": ("PREREGISTERED-kl.md", "--ppo kl_adapt=1.5e-3 --ppo kl_adapt_final=1.5e-5", 54),
    "clip": ("PREREGISTERED-clip.md", "--ppo anneal_clip=true", 54),
    "ema270": ("PREREGISTERED-ema270.md", "--ppo ema_decay=0.98 --eval-episodes 270", 270),
    "ema95": ("PREREGISTERED-ema95.md", "--ppo ema_decay=0.95 --eval-episodes 270", 270),
    "ema30k": (
        "PREREGISTERED-ema30k.md",
        "--ppo ema_decay=0.98 --eval-episodes 270 --episodes 30000",
        270,
    ),
}
"""The remedy studies, in the order they were run."""


def _count(flags: pd.Series) -> str:
    return f"{int(flags.astype(bool).sum())} of {len(flags)}"


def _span(values: pd.Series, digits: int = 2) -> str:
    lo, hi = float(values.min()), float(values.max())
    return (
        f"{lo:.{digits}f}"
        if round(lo, digits) == round(hi, digits)
        else f"{lo:.{digits}f}–{hi:.{digits}f}"
    )


def _outcome(own: pd.Series, guard: pd.Series | None) -> str:
    if not own.astype(bool).all():
        return "breaks the rule"
    if guard is None:
        return "reference"
    return (
        "keeps the rule and the guard"
        if guard.astype(bool).all()
        else "keeps the rule but fails the guard"
    )


def raw_row() -> dict[str, object]:
    summary = pd.read_csv(W20K / "summary.csv")
    seeds = summary["seed"].tolist()
    fresh = [
        noise.rule(noise.curve(W20K / "noise" / f"curve-s{s}.csv", W20K)[1], "fresh", "f")[
            "f_keeps_rule"
        ]
        for s in seeds
    ]
    return {
        "study": "raw recipe",
        "pre-registration": "PREREGISTERED-20k.md",
        "options": "",
        "seeds run": " ".join(map(str, seeds)),
        "own selection tables": 54,
        "own-table rule": _count(summary["keeps_rule"]),
        "fresh-table rule": _count(pd.Series(fresh)),
        "best.pt on fresh / raw": "1 (itself)",
        "no-DCB ratio": f"{summary['heldout_icm_high_no_dcb_risk_ratio'].max():.3f}",
        "guard": "",
        "outcome": _outcome(summary["keeps_rule"], None),
    }


def study_row(study: str) -> dict[str, object] | None:
    path = W20K / study / "summary.csv"
    if not path.is_file():
        return None
    prereg, options, tables = STUDIES[study]
    s = pd.read_csv(path)
    paired = f"{study}_sel54_keeps_rule" in s  # paired.py's layout; else ema270/study.py's
    own = s[f"{study}_sel54_keeps_rule"] if paired else s["sel270_keeps_rule"]
    fresh = s[f"{study}_fresh270_keeps_rule"] if paired else s["fresh270_keeps_rule"]
    chosen = s[f"{study}_chosen_fresh270"] if paired else s["chosen_fresh270"]
    no_dcb = s[f"{study}_heldout_no_dcb_risk_ratio"] if paired else s["heldout_no_dcb_risk_ratio"]
    ratio = chosen / s["seed"].map(ema270.raw_best_fresh)
    return {
        "study": study,
        "pre-registration": prereg,
        "options": options,
        "seeds run": " ".join(map(str, s["seed"])),
        "own selection tables": tables,
        "own-table rule": _count(own),
        "fresh-table rule": _count(fresh),
        "best.pt on fresh / raw": _span(ratio),
        "no-DCB ratio": f"{no_dcb.max():.3f}",
        "guard": _count(s["guard"]),
        "outcome": _outcome(own, s["guard"]),
    }


def table() -> pd.DataFrame:
    rows = [raw_row()] + [row for row in map(study_row, STUDIES) if row is not None]
    return pd.DataFrame(rows)


if __name__ == "__main__":
    table().to_csv(sys.stdout, index=False)

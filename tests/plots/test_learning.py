"""Learning-curve figures from training logs, and ``plot learning-curves --selection``."""

from __future__ import annotations

import numpy as np
import pandas as pd

from deconflict.plots.learning import selection_figure
from tests.cli_helpers import run_cli


def _log(evals: list[float]) -> pd.DataFrame:
    n = 10 * len(evals)
    col = np.full(n, np.nan)
    col[9::10] = evals
    return pd.DataFrame(
        {
            "update": np.arange(n),
            "episodes": 32 * (np.arange(n) + 1),
            "reward_per_agent": np.linspace(-3, -1, n),
            "eval_nmac_per_fh": col,
        }
    )


def test_selection_figure_marks_each_runs_best_and_twice_it():
    fig = selection_figure({"steady": _log([9.0, 1.0, 0.0, 0.0]), "drift": _log([5, 2, 9.0])})
    (ax,) = fig.axes
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["steady (within 2 x best)", "drift (breaches 2 x best)"]
    lines = ax.get_lines()
    best = [ln for ln in lines if ln.get_marker() == "o"]
    assert [tuple(ln.get_ydata()) for ln in best] == [(0.0,), (2.0,)]
    bound = [ln for ln in lines if ln.get_linestyle() == "--"]
    assert [tuple(ln.get_ydata()) for ln in bound] == [(0.0, 0.0), (4.0, 4.0)]
    assert ax.get_yscale() == "symlog"


def test_plot_learning_curves_selection_writes_the_figure(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    _log([3.0, 0.5, 0.7]).to_csv(run / "log.csv", index=False)
    out = tmp_path / "sel.png"
    res = run_cli(["plot", "learning-curves", str(run), "--selection", "--out", str(out)], capsys)
    assert res.code == 0, res.err
    assert out.stat().st_size > 1000

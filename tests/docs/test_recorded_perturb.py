"""The perturbation test of the 20,000-episode runs (``PREREGISTERED-perturb.md`` in
``wide-mixture/``): the saved summary is what ``w20k/perturb/summary.py`` computes from the saved
flights, each flown model is its raw run's update 624, the perturbation is the documented one,
and the outcomes the pre-registration records are the summary's."""

from __future__ import annotations

import runpy
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest
import torch

HERE = Path(__file__).resolve().parents[2] / "docs/data/recorded/wide-mixture/w20k/perturb"
SEEDS = (0, 2, 3, 1)


def _script(name: str) -> SimpleNamespace:
    """A study script as a namespace (``main`` does not run)."""
    return SimpleNamespace(**runpy.run_path(str(HERE / name)))


def test_saved_summary_is_recomputed_from_the_saved_flights() -> None:
    summary = _script("summary.py")
    assert tuple(summary.SEEDS) == SEEDS
    pd.testing.assert_frame_equal(
        pd.DataFrame([r for s in SEEDS for r in summary.seed_rows(s)]),
        pd.read_csv(HERE / "summary.csv"),
        check_dtype=False,
        rtol=1e-12,
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_each_flown_model_is_its_runs_last_update_and_flies_deterministically(seed: int) -> None:
    flights = pd.read_csv(HERE / f"perturb-s{seed}.csv")
    own = flights[flights["draw"] == -1]
    assert len(own) == 4 and set(own["root"].astype(str)) == {"selection", "80000"}
    for _, pair in own.groupby("root"):
        assert pair["eval_nmac_per_fh"].nunique() == 1  # flown twice, the same number
    log = pd.read_csv(HERE.parent / f"seed-{seed}" / "log.csv")
    logged = log.dropna(subset=["eval_nmac_per_fh"]).iloc[-1]
    assert int(logged["update"]) == 624
    flown = own[own["root"].astype(str) == "selection"]["eval_nmac_per_fh"].iloc[0]
    assert flown == pytest.approx(logged["eval_nmac_per_fh"], rel=1e-12)
    drawn = flights[flights["draw"] >= 0]
    assert sorted(drawn["eps"].unique()) == [0.001, 0.003, 0.01, 0.03]
    assert (drawn.groupby(["eps", "root"]).size() == 16).all()


def test_the_perturbation_moves_each_tensor_by_eps_times_its_rms_reproducibly() -> None:
    perturbed = _script("perturb.py").perturbed
    state = {"w": torch.randn(200, 50, generator=torch.Generator().manual_seed(0)) * 3.0}
    assert perturbed(state, 0.0, 1) is state
    a, b, c = perturbed(state, 0.01, 1), perturbed(state, 0.01, 1), perturbed(state, 0.01, 2)
    assert torch.equal(a["w"], b["w"]) and not torch.equal(a["w"], c["w"])
    rms = state["w"].pow(2).mean().sqrt()
    assert float((a["w"] - state["w"]).std() / rms) == pytest.approx(0.01, rel=0.05)


def test_the_recorded_outcomes_are_the_summarys() -> None:
    table = pd.read_csv(HERE / "summary.csv")
    matched = table[table["matched"]]
    assert (matched["eps"] == 0.01).all() and len(matched) == 8
    assert (matched["mean_kl"] <= matched["late_update_kl"]).all()
    over = matched.assign(over=matched["max_over_min"] > 2).groupby("set")["over"].sum()
    assert over["selection"] == 2  # undecided, as the pre-registration records
    assert over["80000"] == 3
    assert (table[table["eps"] == 0.03]["max_over_min"] > 4.9).all()

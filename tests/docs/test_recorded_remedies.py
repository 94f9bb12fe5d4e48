"""The remedy tests of the 20,000-episode runs (``PREREGISTERED-entropy.md``,
``PREREGISTERED-ema20k.md``, ``PREREGISTERED-kl.md`` and ``PREREGISTERED-clip.md`` in
``wide-mixture/``): each saved summary is
what ``w20k/paired.py`` computes from the saved runs and flights, each run is its pre-registered
command, its own 54-table rule is ``heldout.json``'s, a moving average leaves training as it was,
the adaptive step size and the clip range followed their documented rules, and the clip runs'
recorded outcome is their summary's."""

from __future__ import annotations

import json
import runpy
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest

W20K = Path(__file__).resolve().parents[2] / "docs/data/recorded/wide-mixture/w20k"
REMEDY = {
    "ent": {"ent_coef_final": 3e-4},
    "ema": {"ema_decay": 0.98},
    "kl": {"kl_adapt": 1.5e-3, "kl_adapt_final": 1.5e-5},
    "clip": {"anneal_clip": True},
}
"""Each study's PPO options beyond the raw recipe, and their values."""
RUNS = [(s, int(p.name.split("-")[1])) for s in REMEDY for p in (W20K / s).glob("seed-[0-9]")]


def test_every_study_has_its_saved_runs() -> None:
    """So that the parametrized tests below never pass by having nothing to check."""
    assert {s for s, _ in RUNS} == set(REMEDY)
    assert sorted(seed for s, seed in RUNS if s == "ema") == [0, 1, 2, 3]  # seed 4 was not run
    assert sorted(seed for s, seed in RUNS if s == "kl") == [0]  # seed 0 decided
    assert sorted(seed for s, seed in RUNS if s == "clip") == [0, 2]  # the others not run


def _paired() -> SimpleNamespace:
    """The study's script as a namespace (it is not a package; ``main`` does not run)."""
    return SimpleNamespace(**runpy.run_path(str(W20K / "paired.py")))


@pytest.mark.parametrize("study", sorted({s for s, _ in RUNS}))
def test_saved_summary_is_recomputed_from_the_saved_runs(study: str) -> None:
    pd.testing.assert_frame_equal(
        _paired().table(study).reset_index(drop=True),
        pd.read_csv(W20K / study / "summary.csv"),
        check_dtype=False,
        rtol=1e-12,
    )


@pytest.mark.parametrize(("study", "seed"), sorted(RUNS))
def test_each_run_is_the_registered_command_and_its_rule_is_heldouts(study: str, seed: int) -> None:
    options = REMEDY[study]
    train = json.loads((W20K / study / f"seed-{seed}" / "config.json").read_text())["train"]
    raw = json.loads((W20K / f"seed-{seed}" / "config.json").read_text())["train"]
    for option, value in options.items():
        assert train["ppo"][option] == pytest.approx(value)
    assert train["keep_evaluated"] is True
    assert {k for k in train.keys() | raw.keys() if train.get(k) != raw.get(k)} == {
        "ppo",
        "keep_evaluated",
    }
    assert {k for k in train["ppo"] if train["ppo"][k] != raw["ppo"].get(k)} == set(options)
    row = pd.read_csv(W20K / study / "summary.csv").set_index("seed").loc[seed]
    assert bool(row["same_training"]) is (study == "ema")  # an average changes only selection
    s = json.loads((W20K / study / f"seed-{seed}" / "heldout.json").read_text())["stability"]
    assert row[f"{study}_sel54_ratio"] == pytest.approx(s["ratio_after_best"], rel=1e-12)
    assert bool(row[f"{study}_sel54_keeps_rule"]) is (not s["collapsed"])
    fresh = pd.read_csv(W20K / study / f"curve-s{seed}.csv")
    assert len(fresh) == s["evaluations"] and (fresh["tables"] == 270).all()
    assert (fresh["root"].astype(str) == "80000").all()


def test_the_entropy_weight_falls_to_a_tenth_over_the_run() -> None:
    seeds = [seed for study, seed in RUNS if study == "ent"]
    assert seeds, "no saved entropy-schedule runs"
    for seed in seeds:
        log = pd.read_csv(W20K / "ent" / f"seed-{seed}" / "log.csv")
        assert log["ent_coef"].iloc[0] == pytest.approx(3e-3)
        assert log["ent_coef"].iloc[-1] == pytest.approx(3e-4)


def test_the_adaptive_step_size_followed_its_rule_in_every_update() -> None:
    from deconflict.rl.ppo import PPOConfig, adapt_lr_scale, kl_target

    seeds = [seed for study, seed in RUNS if study == "kl"]
    for seed in seeds:
        log = pd.read_csv(W20K / "kl" / f"seed-{seed}" / "log.csv")
        cfg = PPOConfig(**REMEDY["kl"])
        updates = len(log)
        scale = 1.0
        for row in log.itertuples():
            assert row.kl_target == pytest.approx(kl_target(cfg, row.update, updates), rel=1e-12)
            assert row.lr_scale == pytest.approx(scale, rel=1e-12)
            assert row.learning_rate == pytest.approx(
                1e-4 * scale * (1 - row.update / updates), rel=1e-12
            )
            scale = adapt_lr_scale(scale, row.approx_kl, row.kl_target)
        assert log["lr_scale"].min() < 0.05  # it did cut the step size (to 0.04)


def test_the_clip_runs_annealed_the_clip_range_and_their_outcome_is_the_summarys() -> None:
    from deconflict.rl.ppo import PPOConfig, clip_range

    summary = pd.read_csv(W20K / "clip" / "summary.csv").set_index("seed")
    for seed in summary.index:
        log = pd.read_csv(W20K / "clip" / f"seed-{seed}" / "log.csv")
        expected = [clip_range(PPOConfig(anneal_clip=True), u, len(log)) for u in log["update"]]
        assert log["clip_coef"].tolist() == pytest.approx(expected, rel=1e-12)
    # PREREGISTERED-clip.md: tests 1 and 2 hold, the guard's best.pt clause (1.5x raw) fails
    assert summary["clip_sel54_keeps_rule"].all() and summary["clip_fresh270_keeps_rule"].all()
    assert (summary["clip_heldout_no_dcb_risk_ratio"] <= 0.2).all()
    assert (summary["clip_chosen_fresh270"] > 1.5 * summary["raw_chosen_fresh270"]).all()
    assert summary["guard_no_dcb"].all() and not summary["guard_best_pt"].any()
    assert not summary["guard"].any()  # the column says what the note says: the guard fails

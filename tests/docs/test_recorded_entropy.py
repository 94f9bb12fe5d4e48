"""The entropy-schedule study of the 20,000-episode runs (``PREREGISTERED-entropy.md`` in
``wide-mixture/``): its saved summary is what ``w20k/ent/summary.py`` computes from the saved
runs and flights, each run is the pre-registered command, and its own 54-table rule is
``heldout.json``'s."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

import pandas as pd
import pytest

from tests.docs.scripts import load_script

W20K = Path(__file__).resolve().parents[2] / "docs/data/recorded/wide-mixture/w20k"
ENT = W20K / "ent"
SEEDS = sorted(int(p.name.split("-")[1]) for p in ENT.glob("seed-[0-9]"))


def _summary() -> ModuleType:
    return load_script("ent_summary", ENT / "summary.py")


def test_saved_summary_is_recomputed_from_the_saved_runs() -> None:
    assert SEEDS, "no saved runs"
    pd.testing.assert_frame_equal(
        _summary().table().reset_index(drop=True),
        pd.read_csv(ENT / "summary.csv"),
        check_dtype=False,
        rtol=1e-12,
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_each_run_is_the_registered_command_and_its_rule_is_heldouts(seed: int) -> None:
    train = json.loads((ENT / f"seed-{seed}" / "config.json").read_text())["train"]
    raw = json.loads((W20K / f"seed-{seed}" / "config.json").read_text())["train"]
    assert train["ppo"]["ent_coef_final"] == pytest.approx(3e-4)
    assert train["keep_evaluated"] is True
    differ = {k for k in train.keys() | raw.keys() if train.get(k) != raw.get(k)}
    assert differ == {"ppo", "keep_evaluated"}
    assert {k for k in train["ppo"] if train["ppo"][k] != raw["ppo"][k]} == {"ent_coef_final"}
    log = pd.read_csv(ENT / f"seed-{seed}" / "log.csv")
    assert log["ent_coef"].iloc[0] == pytest.approx(3e-3)
    assert log["ent_coef"].iloc[-1] == pytest.approx(3e-4)
    row = pd.read_csv(ENT / "summary.csv").set_index("seed").loc[seed]
    s = json.loads((ENT / f"seed-{seed}" / "heldout.json").read_text())["stability"]
    assert row["ent_sel54_ratio"] == pytest.approx(s["ratio_after_best"], rel=1e-12)
    assert bool(row["ent_sel54_keeps_rule"]) is (not s["collapsed"])
    fresh = pd.read_csv(ENT / f"curve-s{seed}.csv")
    assert len(fresh) == s["evaluations"] and (fresh["tables"] == 270).all()
    assert (fresh["root"].astype(str) == "80000").all()

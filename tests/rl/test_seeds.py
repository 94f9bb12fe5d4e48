"""``train --seeds``: the seed list, the spread table, and a tiny two-seed run."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from deconflict.cli.train_parse import parse_seed_list
from deconflict.errors import InputError
from deconflict.rl.seeds import spread_table
from tests.cli_helpers import run_cli


def test_seed_list_is_a_count_or_a_list_of_distinct_seeds():
    assert parse_seed_list("3", 5) == [5, 6, 7]
    assert parse_seed_list("0, 3,7", 5) == [0, 3, 7]
    assert parse_seed_list("5,", 0) == [5]
    for bad, match in (
        ("0,3,0", "seed 0 twice"),
        ("0", r"\[1, 1000\]"),
        ("x", "count N or a list"),
        ("", "empty"),
        ("1,-2", "--seeds"),
    ):
        with pytest.raises(InputError, match=match):
            parse_seed_list(bad, 0)


def report(mac: float, none: float, verdict: str, chosen: int) -> dict:
    marl = {"mac_est_per_100k_fh": mac, "mac_est_upper95_per_100k_fh": 2 * mac}
    marl.update(nmac_per_fh=mac / 10, lowc_per_fh=1.0, airborne_delay_s=3.0, ground_delay_s=9.0)
    marl["tls_verdict"] = verdict
    cond = {"capacity": 7, "dcb_method": "milp", "level": "high", "marl": marl}
    cond.update(none={"mac_est_per_100k_fh": none}, risk_ratio=mac / none if none else None)
    return {"conditions": [cond], "chosen_after_episodes": chosen}


def test_spread_table_gives_each_seed_and_min_median_max():
    table = spread_table(
        {
            0: report(18, 180, "meets", 320),
            1: report(153, 170, "fails", 640),
            2: report(30, 0, "meets", 96),
        }
    ).set_index("metric")
    mac = table.loc["marl mac_est_per_100k_fh"]
    assert mac["condition"] == "C=7 milp high"
    assert [mac["seed_0"], mac["seed_1"], mac["seed_2"]] == [18, 153, 30]
    assert (mac["min"], mac["median"], mac["max"]) == (18, 30, 153)
    ratio = table.loc["risk_ratio"]
    assert math.isnan(ratio["seed_2"])  # no baseline MACs: the ratio is undefined, left out
    assert ratio["min"] == pytest.approx(0.1) and ratio["max"] == pytest.approx(0.9)
    assert table.loc["marl meets_tls", "median"] == 1.0  # most seeds meet it
    assert table.loc["chosen_after_episodes", "median"] == 320


def test_two_tiny_seeds_train_into_their_folders_and_write_the_spread(tmp_path, capsys):
    out = tmp_path / "seeds"
    args = ["train", "--capacity", "none", "--episodes-per-update", "2", "--pool-size", "2"]
    args += ["--eval-every", "1", "--eval-episodes", "2", "--episodes", "2", "--no-pipeline"]
    args += ["--heldout-episodes", "2", "--heldout-capacity", "none", "--seeds", "3,8"]
    res = run_cli([*args, "--out", str(out)], capsys)
    assert res.code == 0, res.err
    spread = pd.read_csv(out / "spread.csv").set_index("metric")
    for k in (3, 8):
        config = json.loads((out / f"seed-{k}" / "config.json").read_text())
        assert config["train"]["seed"] == k
        held = json.loads((out / f"seed-{k}" / "heldout.json").read_text())
        cond = held["conditions"][0]
        assert spread.loc["marl nmac_per_fh", f"seed_{k}"] == pytest.approx(
            cond["marl"]["nmac_per_fh"]
        )
        assert spread.loc["collapsed", f"seed_{k}"] == float(held["stability"]["collapsed"])
        assert spread.loc["queue_updates", f"seed_{k}"] == held["stability"]["queue_updates"]
    first = (out / "spread.csv").read_bytes()
    res = run_cli([*args, "--out", str(out)], capsys)  # the same command again: nothing new
    assert res.code == 0, res.err
    assert (out / "spread.csv").read_bytes() == first

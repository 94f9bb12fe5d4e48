"""Spaced plans with and without tactical advisories (``recorded/spacing-tactical/``, quoted in
``docs/concepts.md``): the saved table is what ``collect.py`` makes of the saved run summaries,
each run is the configuration its name says, and the page's numbers are the table's."""

from __future__ import annotations

import runpy
import tomllib
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[2]
HERE = ROOT / "docs/data/recorded/spacing-tactical"


def test_the_table_is_collected_from_the_saved_summaries(tmp_path: Path) -> None:
    collect = runpy.run_path(str(HERE / "collect.py"))
    out = tmp_path / "t.csv"
    collect["main"].__globals__["sys"].argv = ["collect.py", str(HERE / "flown"), str(out)]
    collect["main"]()
    pd.testing.assert_frame_equal(pd.read_csv(out), pd.read_csv(HERE / "spacing_tactical.csv"))


def test_each_run_is_what_its_name_says() -> None:
    names = [line.split(": ")[0] for line in (HERE / "flown/commands.txt").read_text().splitlines()]
    assert len(names) == 14
    for name in names:
        config = tomllib.loads((HERE / "flown" / name / "experiment.toml").read_text())
        strategic, tactical = config["strategic"], config["tactical"]
        assert config["demand"]["level"] == "high" and config["seed"] == 0, name
        assert strategic["method"] == "heuristic" and strategic["min_spacing_s"] == 11.0, name
        assert strategic.get("capacity") == (7 if name.startswith("c7s11") else None), name
        unc, uncertain = config["uncertainty"], "-unc-" in name
        assert (unc["departure"], unc["departure_sd_s"]) == (
            ("normal", 15.0) if uncertain else ("none", 0.0)
        ), name
        assert unc["speed_factor_sd"] == (0.03 if uncertain else 0.0), name
        kind = name.rsplit("-", 1)[1]
        assert tactical["method"] == ("marl" if kind.startswith("marl") else kind), name
        assert ("marl-c7" in str(tactical.get("model", ""))) == (kind == "marlc7"), name


def test_the_concepts_page_quotes_the_table() -> None:
    t = pd.read_csv(HERE / "spacing_tactical.csv")
    est = t.set_index(["plan (heuristic)", "tactical", "uncertainty"])["est. MAC / 1e5 fh (pooled)"]
    unc = "σ = 15 s, 3 %"
    assert round(est["11 s spacing", "MARL (marl-wide)", "none"], 1) == 3.9
    assert round(est["11 s spacing", "MARL (marl-c7)", "none"], 1) == 8.3
    assert round(est["C = 7 and 11 s spacing", "MARL (marl-wide)", "none"], 2) == 0.12
    assert est["11 s spacing", "none", "none"] == 0 == est["C = 7 and 11 s spacing", "none", "none"]
    a, b = est["11 s spacing", "none", unc], est["11 s spacing", "MARL (marl-wide)", unc]
    c, d = (
        est["C = 7 and 11 s spacing", "none", unc],
        est["C = 7 and 11 s spacing", "MARL (marl-wide)", unc],
    )
    assert (round(a), round(b), round(a / b, 1)) == (833, 172, 4.8)
    assert (round(c), round(d), round(c / d, 1)) == (626, 112, 5.6)
    page = (ROOT / "docs/concepts.md").read_text()
    assert "<!-- csv: recorded/spacing-tactical/spacing_tactical.csv -->" in page
    assert "4.8× (833 →\n  172) and 5.6× (626 → 112)" in page

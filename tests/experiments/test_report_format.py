"""The report's number formats and its one table helper."""

from __future__ import annotations

import math

import pytest

from deconflict.experiments.paper import PAPER_P_MAC_GIVEN_NMAC, paper_risk_ratio
from deconflict.experiments.report_format import fixed, fmt, md_table, pct, sci, span


def test_missing_values_are_dashes_never_nan():
    for f in (fmt, fixed, sci):
        assert f(math.nan) == "–" and f(None) == "–"
    assert pct(1.0, 0.0) == "–" and span([math.nan]) == "–"
    assert fmt(1234.5, 0.25) == "1,234.50 ± 0.25" and fixed(1234.5) == "1234.50"


def test_paper_numbers_written_as_the_paper_writes_them():
    assert sci(PAPER_P_MAC_GIVEN_NMAC) == "5.038e-3"
    assert fmt(paper_risk_ratio("rule", "high")) == "4.42"  # 908.25 / 205.53
    assert span([0.8412, 0.9401, math.nan]) == "0.84–0.94×" and span([1.0, 1.001]) == "1.00×"


def test_table_aligns_and_keeps_a_pipe_inside_its_cell():
    text = md_table(["basis", "P(MAC|NMAC)"], [["sample_1s", "0.005"]])
    assert text.splitlines() == [
        "| basis | P(MAC\\|NMAC) |",
        "| --- | ---: |",
        "| sample_1s | 0.005 |",
    ]
    assert md_table(["a", "b"], [], "rl").splitlines()[1] == "| ---: | --- |"


def test_table_rejects_a_row_of_another_length():
    with pytest.raises(ValueError, match="2 columns"):
        md_table(["a", "b"], [["1", "2", "3"]])

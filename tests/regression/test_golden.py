"""Golden metrics of a small fixed study: refactors must leave every number where it was.

``golden.json`` holds the summary of each configuration below (4 runs, root seed 11), written
by ``python -m tests.regression.test_golden`` on the code before the architecture refactor of
issue 12 (commit 8d6a8f2); ``reproduce --quick`` gave identical tables before and after it. A
deliberate change of behaviour regenerates the file, and its commit says why.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from deconflict.experiments.config import RunConfig
from deconflict.experiments.montecarlo import run_monte_carlo
from deconflict.metrics.basis import BASES, MacModel
from deconflict.metrics.summary import summarize

GOLDEN = Path(__file__).with_name("golden.json")
RUNS, SEED = 4, 11
CONFIGS = {
    "none": RunConfig(),
    "rule": RunConfig(level="medium", tactical="rule"),
    "milp C=4": RunConfig(strategic="milp", capacity=4),
    "rule+heuristic C=6": RunConfig(strategic="heuristic", capacity=6, tactical="rule"),
    # marl-c7 by name: it was the default when the golden file was written
    "marl+milp C=7": RunConfig(strategic="milp", capacity=7, tactical="marl", model="marl-c7"),
    "rule, paper preset, follower deleted": RunConfig(
        tactical="rule", rule_preset="paper", on_mac="remove-follower"
    ),
}
METRICS = (
    "flight_hours",
    "lowc_per_fh",
    "nmac_per_fh",
    "mac_est_per_100k_fh",
    "nmac_encounters_per_fh",
    "mac_events",
    "ground_delay_s",
    "airborne_delay_s",
    "alerts_per_flight",
    "commands_per_flight",
)


def measure() -> dict[str, dict[str, float]]:
    mac = MacModel((), 0.005)
    out = {}
    for name, config in CONFIGS.items():
        episodes = run_monte_carlo(config.spec(RUNS, SEED)).episodes
        basis = BASES["paper"] if config.on_mac == "remove-follower" else BASES["default"]
        stats = summarize(episodes, mac.with_p(_p(basis), basis), basis)
        out[name] = {k: float(stats[k]) for k in METRICS}
    return out


def _p(basis):
    from deconflict.metrics.basis import PMacValue

    return PMacValue(0.25, basis.p_measured_on, "regression constant")


@pytest.fixture(scope="module")
def measured():
    return measure()


@pytest.mark.parametrize("name", list(CONFIGS))
def test_metrics_equal_the_golden_ones(measured, name):
    golden = json.loads(GOLDEN.read_text(encoding="utf-8"))[name]
    for key in METRICS:
        want, got = golden[key], measured[name][key]
        assert (math.isnan(want) and math.isnan(got)) or got == pytest.approx(want, rel=1e-9), (
            f"{name}: {key} = {got}, golden {want}"
        )


if __name__ == "__main__":
    GOLDEN.write_text(json.dumps(measure(), indent=2, sort_keys=True) + "\n", encoding="utf-8")

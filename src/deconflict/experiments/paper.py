"""The reference paper's published numbers (SPEC §6), to compare our reproduction against.

Values are the paper's means (it gives no confidence intervals); ``None``
marks a cell the paper leaves empty ("–").
"""

from __future__ import annotations

# Defined where the code uses them, re-exported so the report reads every paper number here.
from deconflict.metrics.basis import PAPER_P_MAC_GIVEN_NMAC as PAPER_P_MAC_GIVEN_NMAC
from deconflict.metrics.basis import TLS_MAC_PER_100K_FH as TLS_MAC_PER_100K_FH

LEVELS = ("high", "medium", "low")
"""Demand levels in the paper's column order."""

PAPER_SCENARIO = "icm-paper-v1"
"""The network the paper's numbers were measured on: studies on another one show none of them."""

COMPARISON_METRICS = (
    ("lowc_per_fh", "LoWC / fh"),
    ("mac_est_per_100k_fh", "est. MAC / 1e5 fh"),
    ("alerts_per_flight", "alerts per flight"),
    ("airborne_delay_s", "airborne delay (s)"),
    ("ground_delay_s", "ground delay (s)"),
)
"""Columns of the paper's "Numerical Results" table: our column name, label."""

_NONE3 = (None, None, None)

PAPER_COMPARISON: dict[str, dict[str, tuple[float | None, float | None, float | None]]] = {
    "no intervention": {
        "lowc_per_fh": (467.0, 313.0, 162.4),
        "mac_est_per_100k_fh": (205.53, 137.62, 76.19),
        "alerts_per_flight": _NONE3,
        "airborne_delay_s": (0.0, 0.0, 0.0),
        "ground_delay_s": (28.7, 9.1, 3.5),
    },
    "rule": {
        "lowc_per_fh": (1263.3, 908.5, 376.7),
        "mac_est_per_100k_fh": (908.25, 559.46, 193.73),
        "alerts_per_flight": (73.1, 66.0, 50.2),
        "airborne_delay_s": (260.3, 191.3, 93.6),
        "ground_delay_s": (28.7, 9.1, 3.5),
    },
    "MARL": {
        "lowc_per_fh": (792.4, 232.5, 127.8),
        "mac_est_per_100k_fh": (195.51, 17.53, 30.85),
        "alerts_per_flight": (25.9, 22.8, 15.5),
        "airborne_delay_s": (71.4, 78.3, 26.4),
        "ground_delay_s": (28.7, 9.1, 3.5),
    },
    "DCB C=1": {
        "lowc_per_fh": (0.0, 0.0, 0.0),
        "mac_est_per_100k_fh": (0.0, 0.0, 0.0),
        "alerts_per_flight": _NONE3,
        "airborne_delay_s": (0.0, 0.0, 0.0),
        "ground_delay_s": (2566.1, 2580.9, 2444.4),
    },
    "rule+DCB C=4": {
        "lowc_per_fh": (25.9, 34.8, 30.8),
        "mac_est_per_100k_fh": (0.74, 0.77, 0.92),
        "alerts_per_flight": (22.6, 32.1, 25.6),
        "airborne_delay_s": (15.0, 23.7, 18.7),
        "ground_delay_s": (505.2, 406.2, 293.0),
    },
    "MARL+DCB C=7": {
        "lowc_per_fh": (45.6, 62.8, 49.6),
        "mac_est_per_100k_fh": (0.66, 0.65, 0.51),
        "alerts_per_flight": (18.1, 19.5, 16.5),
        "airborne_delay_s": (30.8, 32.9, 22.2),
        "ground_delay_s": (158.4, 74.4, 19.9),
    },
}
"""The paper's "Numerical Results" table by method label (:attr:`RunConfig.label`)."""

PAPER_SWEEP: dict[str, tuple[float, ...]] = {
    "none": (0, 41.55, 56.89, 75.51, 84.32, 61.52, 122.14, 112.65, 145.36, 163.31, 155.52),
    "rule": (0, 0.12, 0.68, 0.74, 10.30, 43.06, 115.34, 242.24, 370.52, 623.08, 673.24),
    "marl": (0, 0, 0, 0.85, 0.90, 0.71, 0.66, 3.70, 23.88, 23.49, 32.39),
}
"""The paper's capacity sweep: est. MAC / 1e5 fh at high demand for C = 1..11, by tactical."""

PAPER_P_MAC_RUNS = 200
"""Unmitigated runs the paper used to estimate P(MAC|NMAC)."""

PAPER_TRAINING_EPISODES = 150_000
"""Training episodes of the paper's MARL policy."""
PAPER_TRAINING_HARDWARE = "two GPUs"
"""What the paper's policy was trained on."""

AUTHORS_MAC_M = 10.0
"""The authors' code counts a MAC when a pair is closer than this [m], at every step of
:data:`AUTHORS_STEP_S`."""
AUTHORS_STEP_S = 1.0
"""Time step of the authors' code [s]: it checks separation (the 1 s samples of the paper's
P(MAC|NMAC)) and its rule-based method decides once per step."""

# The authors' fixed ETAs are an input of the planner: ``strategic.problem.PAPER_ETA_S``; the
# rule's single boundary of their code: ``tactical.rule.AUTHORS_SLOW_RANGE_M``. Both modules
# load numpy, and the CLI imports this one at start-up, so the report reads them there.


def paper_sweep(tactical: str, capacity: int) -> float | None:
    """The paper's sweep value at ``capacity`` (None outside C = 1..11 or for other methods)."""
    values = PAPER_SWEEP.get(tactical)
    if values is None or not 1 <= capacity <= len(values):
        return None
    return float(values[capacity - 1])


def paper_value(method: str, metric: str, level: str) -> float | None:
    """The paper's ``metric`` of ``method`` at demand ``level`` (None: an empty cell)."""
    values = PAPER_COMPARISON.get(method, {}).get(metric)
    if values is None or level not in LEVELS:
        return None
    value = values[LEVELS.index(level)]
    return None if value is None else float(value)


def paper_risk_ratio(method: str, level: str) -> float | None:
    """The paper's estimated MACs of ``method`` ÷ those of no intervention at ``level``."""
    mac = paper_value(method, "mac_est_per_100k_fh", level)
    none = paper_value("no intervention", "mac_est_per_100k_fh", level)
    return None if mac is None or not none else mac / none


def paper_tls_capacity(tactical: str, tls: float) -> int | None:
    """Largest C of the paper's sweep meeting the TLS for ``tactical`` (None if none does)."""
    values = PAPER_SWEEP.get(tactical, ())
    meeting = [c for c, v in enumerate(values, start=1) if v <= tls]
    return max(meeting) if meeting else None

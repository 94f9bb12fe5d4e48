"""Counting bases of the safety metrics, P(MAC|NMAC) per basis, and TLS verdicts with confidence.

A *basis* fixes every convention behind a safety number (SPEC §3, §3.1):
which count of pairs inside a threshold the rates use, which flight hours
divide them, which NMAC count the estimated MACs multiply, what happens at a
MAC and how alerts are counted.

Estimated MACs are E[N_MAC] = P(MAC|NMAC) · β · N_NMAC. For the estimate to
be consistent, P must be measured on the same count as N_NMAC: on unmitigated
traffic, P_b = (collisions) ÷ (NMAC count on basis b), so that the estimate of
unmitigated traffic is β times the collisions that traffic really had, on any
basis b. :data:`P_BASES` names the NMAC counts P can be measured on.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from deconflict.errors import InputError

if TYPE_CHECKING:
    import pandas as pd

PAPER_P_MAC_GIVEN_NMAC = 5.038e-3
"""P(MAC | NMAC) of the paper (200 unmitigated runs, NMACs sampled every 1 s: SPEC §3.1)."""
ACAS_X_RISK_RATIO = 0.005
"""β: P(NMAC with ACAS X) / P(NMAC without), from Katz (2022) table 5 (the paper's choice)."""
TLS_MAC_PER_100K_FH = 0.94
"""Target level of safety: estimated MACs per 100,000 flight hours."""

P_BASES: dict[str, str] = {
    "encounter": "nmac_encounters",
    "interval": "nmac_pair_steps",
    "sample_1s": "nmac_samples_1s",
    "sample_decision": "nmac_samples",
}
"""NMAC counts a P(MAC|NMAC) can be measured on: basis name -> episode-table column.
``encounter``: entries into 150 m; ``interval``: decision intervals (5 s) during which a pair
is inside at any time; ``sample_1s`` / ``sample_decision``: pairs inside at whole seconds /
at decision instants."""

MAC_COUNT = "mac_encounters"
"""The numerator of every P(MAC|NMAC): MACs that happened (one per collision when a collision
ends the flights)."""


@dataclass(frozen=True)
class Basis:
    """The conventions behind one set of safety numbers."""

    name: str
    """``default`` or ``paper``."""
    rate_count: str
    """Episode-table suffix of the counts in ``*_per_fh``: ``pair_steps`` or ``samples``."""
    hours: str
    """Episode-table column of the flight hours that divide every rate."""
    estimate_p_basis: str
    """The :data:`P_BASES` count that estimated MACs multiply."""
    p_measured_on: str
    """The basis its P(MAC|NMAC) must be measured on (equal to ``estimate_p_basis`` unless the
    basis reproduces a mismatch on purpose)."""
    on_mac: str
    """Simulation mode at a MAC that this basis assumes (``--on-mac`` overrides it)."""
    alerts: str
    """Episode-table column reported as ``alerts_per_flight``."""
    description: str
    """One line for reports."""


BASES: dict[str, Basis] = {
    "default": Basis(
        name="default",
        rate_count="pair_steps",
        hours="flight_hours",
        estimate_p_basis="encounter",
        p_measured_on="encounter",
        on_mac="remove-both",
        alerts="alerts_per_flight",
        description=(
            "exact separation; rates per decision interval per airborne hour; estimated MACs from "
            "NMAC encounters with P(MAC|NMAC) per encounter; a collision ends both flights; "
            "alerts = changes of the commanded speed"
        ),
    ),
    "paper": Basis(
        name="paper",
        rate_count="samples",
        hours="paper_flight_hours",
        estimate_p_basis="sample_decision",
        p_measured_on="sample_1s",
        on_mac="remove-follower",
        alerts="commands_per_flight",
        description=(
            "the authors' code: pairs inside at 5 s instants; hours from release to 100 m past the "
            "last waypoint before the destination; the follower deleted at a MAC; alerts = speed "
            "commands issued; P(MAC|NMAC) = 5.038e-3 (measured on 1 s samples)"
        ),
    ),
}
"""The two bases of ``--basis`` (SPEC §3, §3.1)."""


def get_basis(name: str) -> Basis:
    """The basis called ``name``; an :class:`InputError` naming the choices otherwise."""
    if name not in BASES:
        raise InputError(f"unknown basis '{name}': use one of {', '.join(BASES)}")
    return BASES[name]


@dataclass(frozen=True)
class PMacValue:
    """A P(MAC|NMAC) with where it comes from."""

    value: float
    """P(MAC | NMAC) [-]."""
    basis: str
    """The :data:`P_BASES` count it was measured on."""
    source: str
    """Where it comes from (a file, the paper, an option), for configs and reports."""
    scenario: str | None = None
    """The scenario it was measured on (None: not known, e.g. a number on the command line)."""
    ci95: tuple[float, float] | None = None
    """Bootstrap 95 % interval, when measured."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.value) and 0.0 < self.value <= 1.0):
            raise InputError(
                f"P(MAC|NMAC) must lie in (0, 1] (got {self.value:g} from {self.source})"
            )
        if self.basis not in P_BASES:
            raise InputError(
                f"P(MAC|NMAC) basis '{self.basis}' ({self.source}) is not one of "
                f"{', '.join(P_BASES)}"
            )


def paper_p_mac() -> PMacValue:
    """The paper's 5.038e-3, measured by the authors on 1 s samples."""
    return PMacValue(PAPER_P_MAC_GIVEN_NMAC, "sample_1s", "the paper (5.038e-3)", "icm-paper-v1")


def measured_p_values(path: Path) -> dict[str, PMacValue]:
    """Every basis' P(MAC|NMAC) from a ``pmac.json`` written by ``deconflict experiment pmac``.

    Raises:
        InputError: the file is missing, not JSON, or has no per-basis estimates.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        bases = data["bases"]
        scenario = str(data["scenario"])
        return {
            name: PMacValue(
                float(est["p_mac_given_nmac"]),
                name,
                f"{path} ({est['mac']:.0f} MACs / {est['nmac']:.0f} NMAC counts, "
                f"{data['runs']:.0f} runs)",
                scenario,
                (float(est["ci95_low"]), float(est["ci95_high"])),
            )
            for name, est in bases.items()
            if name in P_BASES and est.get("p_mac_given_nmac") is not None
        }
    except FileNotFoundError:
        raise InputError(f"P(MAC|NMAC) file {path} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise InputError(
            f"{path} is not a P(MAC|NMAC) file written by 'deconflict experiment pmac' "
            f"({type(err).__name__}: {err})"
        ) from None


@dataclass(frozen=True)
class MacModel:
    """How estimated MACs are derived from observed NMACs: E[N_MAC] = P(MAC|NMAC) · β · N_NMAC.

    ``p_values`` holds a P per :data:`P_BASES` count; a basis' estimate takes the one
    measured on its ``p_measured_on`` count.
    """

    p_values: tuple[PMacValue, ...] = ()
    """P(MAC|NMAC) per measured basis (the default basis takes its per-encounter one)."""
    risk_ratio_beta: float = ACAS_X_RISK_RATIO
    """β, the ACAS X risk ratio [-]."""
    paper_p: PMacValue = field(default_factory=lambda: paper_p_mac())
    """The P the paper basis multiplies its 5 s samples by: the paper's 5.038e-3 unless given."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.risk_ratio_beta <= 1.0:
            raise InputError(f"risk_ratio_beta must lie in [0, 1] (got {self.risk_ratio_beta})")

    def p(self, p_basis: str) -> PMacValue | None:
        """The P measured on ``p_basis`` (None if this model has none)."""
        return next((v for v in self.p_values if v.basis == p_basis), None)

    def with_p(self, value: PMacValue, basis: Basis | None = None) -> MacModel:
        """This model with ``value`` as the P of ``basis`` (the paper basis' own P for
        ``paper``, else the measured P of ``value.basis``)."""
        if basis is not None and basis.name == "paper":
            return replace(self, paper_p=value)
        rest = tuple(v for v in self.p_values if v.basis != value.basis)
        return replace(self, p_values=(value, *rest))

    def require(self, basis: Basis) -> PMacValue:
        """The P of ``basis``' estimate.

        Raises:
            InputError: none was measured on that basis.
        """
        if basis.name == "paper":
            return self.paper_p
        value = self.p(basis.p_measured_on)
        if value is None:
            known = ", ".join(f"{v.basis} ({v.source})" for v in self.p_values) or "none"
            raise InputError(
                f"no P(MAC|NMAC) measured on the '{basis.p_measured_on}' basis, which the "
                f"'{basis.name}' basis needs (given: {known}); measure it with 'deconflict "
                "experiment pmac' and pass its pmac.json with --p-mac"
            )
        return value

    def config(self) -> dict[str, Any]:
        """What goes into a run's config.json."""
        return {
            "risk_ratio_beta": self.risk_ratio_beta,
            "paper_basis_p_mac_given_nmac": {
                "value": self.paper_p.value,
                "source": self.paper_p.source,
            },
            "p_mac_given_nmac": {
                v.basis: {
                    "value": v.value,
                    "source": v.source,
                    "scenario": v.scenario,
                    "ci95": list(v.ci95) if v.ci95 else None,
                }
                for v in self.p_values
            },
        }


def check_scenario(value: PMacValue, scenario: str) -> None:
    """Refuse a P(MAC|NMAC) measured on another scenario, naming both."""
    if value.scenario is not None and value.scenario != scenario:
        raise InputError(
            f"P(MAC|NMAC) {value.value:.4g} from {value.source} was measured on scenario "
            f"'{value.scenario}', not on '{scenario}': measure it on this scenario with "
            f"'deconflict experiment pmac --scenario {scenario}'"
        )


def parse_p_mac(text: str, basis: Basis, scenario: str) -> PMacValue:
    """``--p-mac`` as given: ``paper``, a ``pmac.json`` path, ``VALUE`` or ``VALUE:P_BASIS``.

    A bare number is taken as measured on the basis' own count. Raises
    :class:`InputError` for a value outside (0, 1], a file or value of another scenario
    or basis (naming both), or text that is none of these.
    """
    if text == "paper":
        value = paper_p_mac()
    elif text.endswith(".json") or Path(text).is_file():
        values = measured_p_values(Path(text))
        value = values.get(basis.p_measured_on)  # type: ignore[assignment]
        if value is None:
            raise InputError(
                f"{text} has no P(MAC|NMAC) on the '{basis.p_measured_on}' basis that the "
                f"'{basis.name}' basis needs (it has: {', '.join(values) or 'none'})"
            )
    else:
        number, _, on = text.partition(":")
        try:
            p = float(number)
        except ValueError:
            raise InputError(
                f"--p-mac '{text}': give a number in (0, 1] (optionally with its basis, e.g. "
                f"0.0061:sample_1s), 'paper', or a pmac.json file"
            ) from None
        value = PMacValue(p, on or basis.p_measured_on, f"--p-mac {text}")
    check_scenario(value, scenario)
    if value.basis != basis.p_measured_on:
        raise InputError(
            f"P(MAC|NMAC) {value.value:.4g} from {value.source} was measured on the "
            f"'{value.basis}' basis, but the '{basis.name}' basis multiplies it by NMACs counted "
            f"on the '{basis.p_measured_on}' basis"
        )
    return value


def resolve_mac_model(
    p_mac: str | None,
    basis: Basis,
    scenario: str,
    stored: Path | None,
    fallback: Path | None = None,
    beta: float = ACAS_X_RISK_RATIO,
) -> MacModel:
    """The MAC model of a run: the P values stored with its scenario, ``--p-mac`` on top.

    Args:
        p_mac: ``--p-mac`` text (see :func:`parse_p_mac`), or None.
        basis: the basis the numbers are reported on.
        scenario: name of the simulated network.
        stored: the scenario's ``pmac.json``, if it has one.
        fallback: the reference scenario's file, used (and named as such) for a network that
            has none of its own.
        beta: ACAS X risk ratio.
    """
    model = MacModel((), beta)
    if stored is not None:
        values = measured_p_values(stored)
        for v in values.values():
            check_scenario(v, scenario)
        model = MacModel(tuple(values.values()), beta)
    elif fallback is not None:
        values = measured_p_values(fallback)
        model = MacModel(
            tuple(
                replace(
                    v,
                    scenario=None,
                    source=f"{v.source}, measured on {v.scenario}: '{scenario}' has none",
                )
                for v in values.values()
            ),
            beta,
        )
    if p_mac is not None:
        model = model.with_p(parse_p_mac(p_mac, basis, scenario), basis)
    return model


def estimate_p(episodes: pd.DataFrame, p_basis: str) -> float:
    """Pooled P(MAC|NMAC) on ``p_basis``: MACs ÷ NMAC counts, over unmitigated episodes.

    Raises:
        InputError: no NMAC was counted on that basis, so the ratio is undefined.
    """
    nmac = float(episodes[P_BASES[p_basis]].sum())
    if nmac == 0:
        raise InputError(
            f"no NMAC counted on the '{p_basis}' basis in these runs: P(MAC|NMAC) cannot be "
            "estimated; run more episodes"
        )
    return float(episodes[MAC_COUNT].sum()) / nmac


def bootstrap_p(
    episodes: pd.DataFrame, p_basis: str, seed: int = 0, resamples: int = 2000
) -> tuple[float, float]:
    """Percentile-bootstrap 95 % interval of :func:`estimate_p`, resampling whole runs."""
    import numpy as np

    mac = episodes[MAC_COUNT].to_numpy(dtype=float)
    nmac = episodes[P_BASES[p_basis]].to_numpy(dtype=float)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2**31,)))
    idx = rng.integers(0, len(mac), size=(resamples, len(mac)))
    with np.errstate(divide="ignore", invalid="ignore"):
        boot = mac[idx].sum(axis=1) / nmac[idx].sum(axis=1)
    lo, hi = np.nanpercentile(boot, [2.5, 97.5])
    return float(lo), float(hi)

"""``report.md`` of a reproduction, rendered from the files the studies saved.

Every number in the report is read from ``<out>/*.csv`` / ``*.json`` (the training of the
policies from ``reproduce.json``, so no model file is loaded and torch is not imported); the
paper's numbers come from :mod:`deconflict.experiments.paper`; the code version and time from
the folder's ``manifest.json``. The modules ``report_sections``, ``report_bases`` and
``report_discussion`` turn the tables into values and table rows; the Jinja2 templates in
``templates/`` write the sentences around them, chosen by the numbers (a check that fails says
so).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd

from deconflict.errors import InputError
from deconflict.experiments import report_sections as sections
from deconflict.experiments.paper import (
    AUTHORS_MAC_M,
    AUTHORS_STEP_S,
    LEVELS,
    PAPER_P_MAC_GIVEN_NMAC,
    TLS_MAC_PER_100K_FH,
    paper_value,
)
from deconflict.experiments.report_bases import bases, load_basis_results
from deconflict.experiments.report_city import city, load_city
from deconflict.experiments.report_discussion import discussion
from deconflict.experiments.report_format import FILTERS, fmt, md_table
from deconflict.experiments.report_frontier import frontier
from deconflict.folders import atomic_write_text
from deconflict.strategic.problem import PAPER_ETA_S
from deconflict.tactical.rule import AUTHORS_SLOW_RANGE_M

__all__ = ["REQUIRED", "build_report", "fmt", "load_results", "render_report"]

REQUIRED = (
    "reproduce.json",
    "pmac.json",
    "capacity_sweep.csv",
    "tls.csv",
    "comparison_summary.csv",
    "sensitivity.csv",
    "policies.csv",
)
"""Files a reproduction folder must hold for the report (every one that it reads without
asking whether it is there)."""

TEMPLATE = "report.md.j2"
"""The report's template in ``deconflict/experiments/templates/``."""


def _read_json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


def load_results(folder: Path) -> dict[str, Any]:
    """The saved results of a reproduction folder.

    Raises:
        InputError: a file is missing (the folder is not a finished reproduction), or
            ``reproduce.json`` was written before it recorded the shipped policies' training.
    """
    missing = [f for f in REQUIRED if not (folder / f).is_file()]
    if missing:
        raise InputError(
            f"not a finished reproduction: missing {', '.join(missing)} — run "
            "`deconflict reproduce --out` on it again to finish it",
            source=str(folder),
        )
    meta = _read_json(folder / "reproduce.json")
    if "shipped_policies" not in meta:
        raise InputError(
            "reproduce.json has no training record of the shipped policies (an older "
            "deconflict wrote it): run the same `deconflict reproduce --out` command on the "
            "folder again; it resumes from the saved episodes and records them",
            source=str(folder / "reproduce.json"),
        )
    manifest = folder / "manifest.json"
    episodes = folder / "episodes.csv"
    return {
        "meta": meta,
        "manifest": _read_json(manifest) if manifest.is_file() else None,
        "shipped_policies": meta["shipped_policies"],
        "pmac": _read_json(folder / "pmac.json"),
        "sweep": pd.read_csv(folder / "capacity_sweep.csv"),
        "tls": pd.read_csv(folder / "tls.csv"),
        "comparison": pd.read_csv(folder / "comparison_summary.csv"),
        "sensitivity": pd.read_csv(folder / "sensitivity.csv"),
        "policies": pd.read_csv(folder / "policies.csv"),
        "episodes": pd.read_csv(episodes) if episodes.is_file() else None,
        # the strategic frontier is optional: reproductions made before it have none
        **{
            key: pd.read_csv(folder / f"{key}.csv") if (folder / f"{key}.csv").is_file() else None
            for key in ("frontier", "frontier_best")
        },
        **load_basis_results(folder),
        **load_city(folder),
    }


def environment() -> jinja2.Environment:
    """The templates' environment: the report's filters, ``table`` and ``paper`` globals."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("deconflict.experiments", "templates"),
        # markdown, not HTML: '<', '≤' and '&' must reach the file as written
        autoescape=False,
        # a name the context lacks is an error, not an empty string in the report
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters.update(FILTERS)
    env.globals.update(table=md_table, paper=paper_value)
    return env


def context(res: dict[str, Any], folder: Path) -> dict[str, Any]:
    """Everything the templates write, from the results of :func:`load_results`."""
    meta = res["meta"]
    return {
        "meta": meta,
        "spec": meta["spec"],
        "levels": list(LEVELS),
        "tls": TLS_MAC_PER_100K_FH,
        "paper_p": PAPER_P_MAC_GIVEN_NMAC,
        "authors": {
            "eta_s": " / ".join(f"{v:g}" for v in dict.fromkeys(PAPER_ETA_S.values())),
            "slow_range_m": AUTHORS_SLOW_RANGE_M,
            "mac_m": AUTHORS_MAC_M,
            "step_s": AUTHORS_STEP_S,
        },
        "setup": sections.setup(res, folder),
        "findings": sections.findings_rows(res),
        "tls_rows": sections.tls_rows(res),
        "comparison": sections.comparison(res),
        "sweep": sections.sweep(res),
        "encounters": sections.encounters(res),
        "bases": bases(res),
        "sensitivity": sections.sensitivity(res),
        "policies": sections.policies(res),
        "discussion": discussion(res),
        "frontier": frontier(res),
        "city": city(res),
    }


def render_report(folder: Path) -> str:
    """The text of ``report.md`` of a reproduction folder (see :func:`load_results`)."""
    folder = Path(folder)
    res = load_results(folder)
    return environment().get_template(TEMPLATE).render(context(res, folder))


def build_report(folder: Path) -> Path:
    """Write ``folder/report.md`` from the saved results and return its path."""
    path = Path(folder) / "report.md"
    atomic_write_text(path, render_report(folder))
    return path

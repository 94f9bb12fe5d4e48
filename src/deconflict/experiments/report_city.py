"""The report's city section (``reproduce --city``), from ``city/capacity_sweep.csv``.

The city is flown on the default basis only, with the reproduction's P(MAC|NMAC), which was
measured on the paper's network: the city has no measurement of its own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from deconflict.experiments.report_format import fixed, fmt, sig
from deconflict.experiments.report_frontier import TACTICAL_NAMES
from deconflict.experiments.reproduce import CITY_FOLDER, CITY_SCENARIO


def load_city(folder: Path) -> dict[str, Any]:
    """The city study's table (None where the reproduction has none)."""
    path = folder / CITY_FOLDER / "capacity_sweep.csv"
    return {"city_capacity_sweep": pd.read_csv(path) if path.is_file() else None}


def city(res: dict[str, Any]) -> dict[str, Any] | None:
    """Rows of the city table and what the text says of them; None without a city study."""
    table = res.get("city_capacity_sweep")
    if table is None or table.empty:
        return None
    none = table[table["tactical"] == "none"].set_index("capacity")["mac_est_per_100k_fh"]
    rows = []
    for _, r in table.sort_values(["capacity"], kind="stable").iterrows():
        base = none.get(r["capacity"])
        ratio = r["mac_est_per_100k_fh"] / base if base else float("nan")
        rows.append(
            [
                f"{int(r['capacity'])}",
                TACTICAL_NAMES.get(str(r["tactical"]), str(r["tactical"])),
                fmt(r["mac_est_per_100k_fh"], r["mac_est_per_100k_fh_ci95"], 1),
                sig(r["mac_est_upper95_per_100k_fh"], 3),
                str(r["tls_verdict"]),
                "–" if r["tactical"] == "none" else fixed(ratio, 2),
                fixed(r["nmac_per_fh"], 2),
                fixed(r["ground_delay_s"], 0),
                fixed(r["airborne_delay_s"], 1),
            ]
        )
    from deconflict.airspace import load_scenario

    network = load_scenario(CITY_SCENARIO)
    episodes = res.get("episodes")
    days = None if episodes is None else episodes[episodes["scenario"] == CITY_SCENARIO]
    meets = table[table["tls_verdict"] == "meets"]
    upper = table["mac_est_upper95_per_100k_fh"].dropna()
    best = table.loc[upper.idxmin()] if not upper.empty else None
    return {
        "scenario": CITY_SCENARIO,
        "routes": len(network.routes),
        "resources": len(network.resources),
        "flights": None if days is None or days.empty else f"{days['flights'].mean():,.0f}",
        "flight_hours": None
        if days is None or days.empty
        else f"{days['flight_hours'].mean():,.0f}",
        "runs": int(table["runs"].min()),
        "capacities": sorted(int(c) for c in set(table["capacity"])),
        "rows": rows,
        "meets": [_point(r) for _, r in meets.iterrows()],
        "lowest": "–" if best is None else sig(best["mac_est_upper95_per_100k_fh"], 3),
        "lowest_at": "no point has a bound" if best is None else _point(best),
        "timing_s": res["meta"].get("timings_s", {}).get("city"),
    }


def _point(r: pd.Series) -> str:
    """``MARL, C = 7``."""
    return f"{TACTICAL_NAMES.get(str(r['tactical']), str(r['tactical']))}, C = {int(r['capacity'])}"

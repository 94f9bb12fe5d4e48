"""Tables of a plan: one row per flight (``plan.csv``), and window occupancy per resource."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from deconflict.airspace.network import Network
from deconflict.airspace.textfile import FORMULA_PREFIXES
from deconflict.demand.schedule import Schedule
from deconflict.strategic.options import StrategicOptions
from deconflict.strategic.plan import DelayPlan
from deconflict.strategic.problem import ETA_MODELS, resolve_capacities, window_index


def plan_resources(network: Network, options: StrategicOptions) -> tuple[str, ...]:
    """Every resource of the network, then any extra waypoint given a capacity in ``options``."""
    extra = [r for r in (options.resource_capacity or {}) if r not in network.resource_ids]
    return (*network.resource_ids, *extra)


def plan_table(
    schedule: Schedule, network: Network, plan: DelayPlan, options: StrategicOptions
) -> pd.DataFrame:
    """One row per flight: ``flight_id, route, scheduled_departure_s, release_s,
    ground_delay_s`` and ``eta_<resource>_s`` (time from departure to the resource [s];
    NaN where the route does not pass it) for every resource."""
    resources = plan_resources(network, options)
    eta = ETA_MODELS[options.eta_mode](schedule, network, resources)
    table = pd.DataFrame(
        {
            "flight_id": schedule.flight_id,
            "route": np.asarray(network.route_ids, dtype=object)[schedule.route],
            "scheduled_departure_s": schedule.scheduled_departure_s,
            "release_s": plan.release_s,
            "ground_delay_s": np.maximum(0.0, plan.release_s - schedule.scheduled_departure_s),
        }
    )
    for j, rid in enumerate(resources):
        table[f"eta_{rid}_s"] = eta[:, j]
    return table


def write_plan_csv(table: pd.DataFrame, path: str | Path) -> None:
    """Write :func:`plan_table` as CSV, text cells made safe to open in a spreadsheet.

    Files reject ids starting with ``= + - @`` already; a schedule built in code may
    still hold one, so such a cell is written with a leading ``'`` (OWASP's advice
    against CSV formula injection) instead of as a formula.
    """
    out = table.copy()
    for name in ("flight_id", "route"):
        out[name] = [_inert(str(v)) for v in out[name]]
    out.to_csv(path, index=False, float_format="%.6f")


def _inert(text: str) -> str:
    return "'" + text if text.startswith((*FORMULA_PREFIXES, "\t", "\r")) else text


def resource_capacities(network: Network, options: StrategicOptions) -> dict[str, int | None]:
    """Capacity per resource of :func:`plan_resources` (None = unconstrained)."""
    caps: dict[str, int | None] = dict.fromkeys(plan_resources(network, options))
    if (
        options.capacity is None
        and not options.resource_capacity
        and not any(r.capacity for r in network.resources)
    ):
        return caps
    ids, values = resolve_capacities(network, options)
    caps.update(zip(ids, (int(v) for v in values), strict=True))
    return caps


def occupancy_table(
    table: pd.DataFrame, capacities: dict[str, int | None], window_s: float
) -> pd.DataFrame:
    """Per resource: capacity, peak flights per window before / after DCB, windows at capacity.

    ``before`` counts arrivals at scheduled departure + ETA, ``after`` at release + ETA.
    """
    rows = []
    for rid, cap in capacities.items():
        eta = table[f"eta_{rid}_s"].to_numpy(dtype=float)
        on = ~np.isnan(eta)
        before = (
            np.bincount(
                window_index(table["scheduled_departure_s"].to_numpy()[on] + eta[on], window_s)
            )
            if on.any()
            else np.zeros(1, dtype=int)
        )
        after = (
            np.bincount(window_index(table["release_s"].to_numpy()[on] + eta[on], window_s))
            if on.any()
            else np.zeros(1, dtype=int)
        )
        rows.append(
            {
                "resource": rid,
                "capacity": cap,
                "flights": int(on.sum()),
                "peak_before": int(before.max()),
                "peak_after": int(after.max()),
                "windows_used": int(np.count_nonzero(after)),
                "windows_at_capacity": int(np.sum(after == cap)) if cap else 0,
                "windows_over_capacity": int(np.sum(after > cap)) if cap else 0,
            }
        )
    return pd.DataFrame(rows)

"""The tables ``deconflict bluesky validate`` prints."""

from __future__ import annotations

import math

from rich.table import Table

from deconflict.bluesky.compare import Comparison
from deconflict.cli.common import console


def _num(value: float, fmt: str = "{:.2f}") -> str:
    return (
        "–"
        if value is None or (isinstance(value, float) and math.isnan(value))
        else fmt.format(value)
    )


def print_comparison(c: Comparison, title: str) -> None:
    """Per flight, per pair, and the metrics of both engines, then the agreement goals."""
    flights = Table(title=f"Arrival times: {title}")
    for col in ("episode", "flight", "route", "ours (s)", "BlueSky (s)", "Δ (s)", "Δ airborne"):
        flights.add_column(col, justify="right")
    for row in c.flights.itertuples():
        flights.add_row(
            str(row.episode),
            str(row.flight_id),
            str(row.route),
            _num(row.arrival_s_ours),
            _num(row.arrival_s_bluesky),
            _num(row.difference_s),
            _num(100 * row.relative_difference, "{:+.2f} %"),
        )
    console.print(flights)
    pairs = Table(title="Minimum separation of every pair within LoWC in either engine")
    for col in ("episode", "pair", "ours (m)", "BlueSky (m)", "NMAC ours", "NMAC BlueSky"):
        pairs.add_column(col, justify="right")
    for row in c.pairs.itertuples():
        pairs.add_row(
            str(row.episode),
            f"{row.flight_a}–{row.flight_b}",
            _num(row.min_distance_m_ours, "{:.1f}"),
            _num(row.min_distance_m_bluesky, "{:.1f}"),
            "yes" if row.nmac_ours else "",
            "yes" if row.nmac_bluesky else "",
        )
    console.print(pairs)
    metrics = Table(title="Metrics (mean ± 95 % CI over runs)")
    for col in ("metric", "ours", "BlueSky", "BlueSky / ours", "in our CI"):
        metrics.add_column(col, justify="right")
    for row in c.metrics.itertuples():
        metrics.add_row(
            str(row.metric),
            f"{_num(row.ours, '{:.4g}')} ± {_num(row.ours_ci95, '{:.2g}')}",
            f"{_num(row.bluesky, '{:.4g}')} ± {_num(row.bluesky_ci95, '{:.2g}')}",
            _num(row.ratio, "{:.4f}"),
            "yes" if row.within_ours_ci95 else "no",
        )
    console.print(metrics)
    console.print(
        f"largest arrival-time difference: {100 * c.max_relative_arrival_difference:.3f} % of "
        f"the airborne time (goal < 2 %); NMAC pairs in ours only: "
        f"{len(c.nmac_pairs_only_ours)}, in BlueSky only: {len(c.nmac_pairs_only_bluesky)}"
    )

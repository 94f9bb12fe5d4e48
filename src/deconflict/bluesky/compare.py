"""Cross-validation tables: the same episodes in our engine and in BlueSky, side by side.

Three tables (:func:`compare`):

* per flight: arrival time in each engine, the difference and the airborne-time ratio;
* per pair that comes within the LoWC distance in either engine: its minimum separation in
  each (exact in ours; straight lines between BlueSky's samples in BlueSky's);
* the metric table of each engine (means and 95 % CIs over runs) and their ratio.

Systematic differences and their causes (measured in ``docs/commands/bluesky.md``):

* turn dynamics: BlueSky flies fly-by turns (it turns before the waypoint, with its bank
  limit), cutting the corner; ours turns at the vertex. A route with a turn is a little
  shorter in BlueSky, so it arrives a fraction of a second earlier; straight routes agree;
* take-off: both create a flight at its origin at cruise speed and altitude; the driver
  creates it at the first BlueSky step after its release, where it would be by then;
* acceleration: both limit it to 3.5 m/s² (OpenAP's rotorcraft limit is ours), but BlueSky
  changes speed in whole steps, ours exactly inside a step;
* sampling: BlueSky's positions are samples every step; separation between samples is
  taken along the straight line joining them, which is exact for straight flight and
  misses the curvature of a turn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from deconflict.experiments.montecarlo import MonteCarloResult


@dataclass(frozen=True)
class Comparison:
    """The three tables of a cross-validation."""

    flights: pd.DataFrame
    """Per flight: ``arrival_s_ours``, ``arrival_s_bluesky``, ``difference_s``,
    ``airborne_ratio`` (BlueSky / ours), ``relative_difference`` of the airborne time."""
    pairs: pd.DataFrame
    """Per pair within LoWC in either engine: ``min_distance_m_ours``, ``…_bluesky``, and
    ``nmac_ours`` / ``nmac_bluesky`` (within the NMAC distance)."""
    metrics: pd.DataFrame
    """Per metric: mean and CI half-width in each engine, and BlueSky / ours."""

    @property
    def max_relative_arrival_difference(self) -> float:
        """Largest |airborne-time difference| / our airborne time over flights that arrived
        in both engines."""
        rel = self.flights["relative_difference"].abs()
        return float(rel.max()) if len(rel.dropna()) else float("nan")

    @property
    def nmac_pairs_only_ours(self) -> pd.DataFrame:
        """Pairs inside the NMAC distance in our engine only."""
        return self.pairs[self.pairs["nmac_ours"] & ~self.pairs["nmac_bluesky"]]

    @property
    def nmac_pairs_only_bluesky(self) -> pd.DataFrame:
        """Pairs inside the NMAC distance in BlueSky only."""
        return self.pairs[~self.pairs["nmac_ours"] & self.pairs["nmac_bluesky"]]


def _min_separation(events: pd.DataFrame) -> pd.DataFrame:
    lowc = events[events["level"] == "lowc"]
    return lowc.groupby(["episode", "flight_a", "flight_b"])["min_distance_m"].min().rename("min")


def compare(
    ours: MonteCarloResult,
    bluesky: MonteCarloResult,
    summary_ours: dict[str, float],
    summary_bluesky: dict[str, float],
    metrics: tuple[str, ...],
    nmac_m: float,
) -> Comparison:
    """The cross-validation tables of the same episodes flown in both engines."""
    key = ["episode", "flight_id"]
    a = ours.flights.set_index(key)
    b = bluesky.flights.set_index(key)
    flights = pd.DataFrame(
        {
            "route": a["route"],
            "arrival_s_ours": a["arrival_s"],
            "arrival_s_bluesky": b["arrival_s"].reindex(a.index),
        }
    )
    flights["difference_s"] = flights["arrival_s_bluesky"] - flights["arrival_s_ours"]
    air_b = (
        b["airborne_time_s"].reindex(a.index).where(b["arrived"].reindex(a.index, fill_value=False))
    )
    air_a = a["airborne_time_s"].where(a["arrived"])
    flights["relative_difference"] = air_b / air_a - 1.0
    pairs = pd.concat(
        [_min_separation(ours.events), _min_separation(bluesky.events)],
        axis=1,
        keys=["min_distance_m_ours", "min_distance_m_bluesky"],
    )
    pairs.columns = ["min_distance_m_ours", "min_distance_m_bluesky"]
    pairs["nmac_ours"] = pairs["min_distance_m_ours"] < nmac_m
    pairs["nmac_bluesky"] = pairs["min_distance_m_bluesky"] < nmac_m
    rows = []
    for m in metrics:
        x, y = summary_ours[m], summary_bluesky[m]
        rows.append(
            {
                "metric": m,
                "ours": x,
                "ours_ci95": summary_ours[f"{m}_ci95"],
                "bluesky": y,
                "bluesky_ci95": summary_bluesky[f"{m}_ci95"],
                "ratio": y / x if x else (np.nan if y else 1.0),
                # a CI of 0 (a metric that is 0 in every run) still admits rounding noise
                "within_ours_ci95": bool(
                    abs(y - x) <= summary_ours[f"{m}_ci95"] or np.isclose(y, x, atol=1e-3)
                ),
            }
        )
    return Comparison(
        flights=flights.reset_index(),
        pairs=pairs.sort_index().reset_index(),
        metrics=pd.DataFrame(rows),
    )

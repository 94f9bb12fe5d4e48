"""Small networks and episodes built in code, for analytic tests."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from deconflict.airspace import Network, parse_network
from deconflict.demand import Schedule
from deconflict.sim import Episode

if TYPE_CHECKING:  # training imports torch: only the helper below needs it
    from deconflict.rl.train import TrainConfig, Trainer

AIRCRAFT = {
    "cruise_speeds_kt": [64, 66, 68, 70],
    "min_speed_kt": 10,
    "max_speed_kt": 70,
    "speed_step_kt": 5,
    "acceleration_mps2": 3.5,
}


def xy_network(
    waypoints: dict[str, tuple[float, float]],
    routes: dict[str, list[str]],
    resources: Sequence[str] = (),
    name: str = "test",
) -> Network:
    """A network from local x/y coordinates [m]."""
    return parse_network(
        {
            "name": name,
            "aircraft": AIRCRAFT,
            "waypoints": {k: {"x_m": x, "y_m": y} for k, (x, y) in waypoints.items()},
            "routes": routes,
            "resources": {r: {} for r in resources},
        }
    )


def episode(
    network: Network,
    routes: Sequence[str],
    departures_s: Sequence[float],
    speeds_mps: Sequence[float],
) -> Episode:
    """One episode with the given flights (released at their scheduled time)."""
    schedule = Schedule(
        flight_id=np.array([f"F{k}" for k in range(len(routes))], dtype=object),
        route=np.array([network.route_index[r] for r in routes]),
        scheduled_departure_s=np.asarray(departures_s, dtype=float),
        cruise_speed_mps=np.asarray(speeds_mps, dtype=float),
    )
    return Episode(schedule, schedule.scheduled_departure_s.copy())


def tiny_network_toml(name: str = "tiny", cruise_speeds_kt: str = "[60]") -> str:
    """A two-route network with one merge M (a capacity-3 resource), in local metres."""
    return f"""\
name = "{name}"
[aircraft]
cruise_speeds_kt = {cruise_speeds_kt}
min_speed_kt = 10
max_speed_kt = 70
speed_step_kt = 5
acceleration_mps2 = 3.5
[waypoints]
A = {{ x_m = 0, y_m = 0 }}
M = {{ x_m = 2000, y_m = 0 }}
B = {{ x_m = 0, y_m = 2000 }}
Z = {{ x_m = 4000, y_m = 0 }}
[routes]
R1 = ["A", "M", "Z"]
R2 = ["B", "M", "Z"]
[resources]
M = {{ capacity = 3 }}
"""


def resumed_after_first_update(cfg: TrainConfig, out: Path) -> tuple[Trainer, Trainer]:
    """A training run in the new folder ``out`` killed right after its first update's checkpoint,
    then resumed by a new trainer: (the killed trainer, the resumed one, not yet trained on)."""
    import pytest

    from deconflict.rl.train import Trainer

    out.mkdir()
    first = Trainer(cfg, out)

    def stop(row: dict[str, float]) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        first.train(stop)
    rest = Trainer(cfg, out)
    rest.load_checkpoint()
    return first, rest

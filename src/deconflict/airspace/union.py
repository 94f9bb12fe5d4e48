"""Several networks as one: the disjoint union that lets episodes of different networks fly
in one simulator batch.

A simulator batch flies one network, but its episodes (rows) never interact: aircraft of
row b only ever meet aircraft of row b. Put side by side, far apart, the routes of several
networks form one network whose row b uses only the routes of the network its episode
belongs to; every row then flies, is observed and is measured exactly as on its own
network, while the whole batch stays one set of arrays. Far apart (a gap of
:data:`UNION_GAP_M` between their bounding boxes) so that no leg of one network meets a leg
of another: intruder detection finds conflict points geometrically, and spurious ones would
only cost memory, but none is cleaner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deconflict.airspace.network import Network, Resource, Route, Waypoint
from deconflict.errors import InputError

UNION_GAP_M = 100_000.0
"""East-west gap between the bounding boxes of two networks of a union [m]."""


@dataclass(frozen=True)
class NetworkUnion:
    """The union of some networks and where each one's routes went."""

    network: Network
    """All routes side by side; ids are ``<network>/<id>``."""
    route_offset: tuple[int, ...]
    """Index in ``network.routes`` of the first route of each part."""
    parts: tuple[Network, ...]
    """The networks joined, in order."""

    def route_index(self, part: int, route: np.ndarray) -> np.ndarray:
        """Route indices of network ``part`` as indices of the union, shape of ``route``."""
        return np.asarray(route) + self.route_offset[part]


def side_by_side(networks: list[Network] | tuple[Network, ...]) -> NetworkUnion:
    """The disjoint union of ``networks`` (module docstring); a single network is returned
    unchanged, so a run over one network flies exactly as before.

    Raises:
        InputError: no network, two with the same name, or different aircraft (one policy's
            speed scales and actions assume one envelope).
    """
    parts = tuple(networks)
    if not parts:
        raise InputError("a union of networks needs at least one network")
    if len(parts) == 1:
        return NetworkUnion(parts[0], (0,), parts)
    names = [n.name for n in parts]
    if len(set(names)) != len(names):
        raise InputError(f"the networks of a union must differ (got {', '.join(names)})")
    for net in parts[1:]:
        if net.aircraft != parts[0].aircraft:
            raise InputError(
                f"networks '{parts[0].name}' and '{net.name}' have different aircraft: one "
                "policy flies one speed envelope; train them apart"
            )
    waypoints: dict[str, Waypoint] = {}
    routes: list[Route] = []
    resources: list[Resource] = []
    offsets: list[int] = []
    x_next = 0.0
    for net in parts:
        xy = np.array([[w.x_m, w.y_m] for w in net.waypoints.values()])
        shift = x_next - float(xy[:, 0].min())
        x_next = float(xy[:, 0].max()) + shift + UNION_GAP_M
        key = f"{net.name}/"
        for w in net.waypoints.values():
            waypoints[key + w.id] = Waypoint(key + w.id, w.x_m + shift, w.y_m)
        offsets.append(len(routes))
        for r in net.routes:
            moved = r.xy_m + np.array([shift, 0.0])
            routes.append(Route(key + r.id, tuple(key + w for w in r.waypoint_ids), moved))
        resources.extend(Resource(key + res.id, res.capacity) for res in net.resources)
    union = Network(
        name="+".join(names),
        waypoints=waypoints,
        routes=tuple(routes),
        resources=tuple(resources),
        aircraft=parts[0].aircraft,
        description="side by side: " + ", ".join(names),
    )
    return NetworkUnion(union, tuple(offsets), parts)

"""Route geometry as padded arrays, for vectorised arc-length -> position lookups."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deconflict.airspace.network import Network


@dataclass(frozen=True)
class RouteTable:
    """All routes of a network, padded to the same number of vertices."""

    vertices_m: np.ndarray
    """Vertex coordinates, shape (n_routes, k_max, 2) [m]; padding repeats the last vertex."""
    cumulative_m: np.ndarray
    """Arc length at each vertex, shape (n_routes, k_max) [m]; padding = +inf."""
    direction: np.ndarray
    """Unit direction of each leg, shape (n_routes, k_max - 1, 2); padding = 0."""
    length_m: np.ndarray
    """Route lengths, shape (n_routes,) [m]."""
    n_legs: np.ndarray
    """Number of legs per route, shape (n_routes,)."""

    @classmethod
    def from_network(cls, network: Network) -> RouteTable:
        """Pad the routes of ``network`` into one table."""
        k_max = max(len(r.waypoint_ids) for r in network.routes)
        n = len(network.routes)
        vertices = np.zeros((n, k_max, 2))
        cumulative = np.full((n, k_max), np.inf)
        direction = np.zeros((n, k_max - 1, 2))
        for i, route in enumerate(network.routes):
            k = len(route.waypoint_ids)
            vertices[i, :k] = route.xy_m
            vertices[i, k:] = route.xy_m[-1]
            cumulative[i, :k] = route.cumulative_m
            direction[i, : k - 1] = np.diff(route.xy_m, axis=0) / route.leg_lengths_m[:, None]
        return cls(
            vertices_m=vertices,
            cumulative_m=cumulative,
            direction=direction,
            length_m=np.array([r.length_m for r in network.routes]),
            n_legs=np.array([len(r.waypoint_ids) - 1 for r in network.routes]),
        )

    def paper_hours_end_m(self, margin_m: float) -> np.ndarray:
        """Arc length at which the paper basis' flight hours end, per route [m] (SPEC §3.1).

        The authors' code (``rule_based_tactical.py`` in ``Shulu-Chen/bluesky``) stores, every
        second, the time at which an aircraft is within 100 m of its route's second-to-last
        waypoint (N_2 on every ``icm-paper-v1`` route), overwriting it, so a flight's hours end
        when it leaves that circle: ``margin_m`` past the waypoint. A route with no waypoint
        between origin and destination ends at the destination.
        """
        last_inner = np.maximum(self.n_legs - 1, 1)
        rows = np.arange(len(self.n_legs))
        anchor = np.where(self.n_legs >= 2, self.cumulative_m[rows, last_inner], self.length_m)
        return np.minimum(anchor + margin_m, self.length_m)

    def leg_index(self, route: np.ndarray, s_m: np.ndarray) -> np.ndarray:
        """Index of the leg that contains arc length ``s_m`` (the last leg at the destination)."""
        inner = self.cumulative_m[route, 1:-1] if self.cumulative_m.shape[1] > 2 else None
        if inner is None:
            return np.zeros_like(route)
        leg = np.count_nonzero(inner <= s_m[..., None], axis=-1)
        return np.minimum(leg, self.n_legs[route] - 1)

    def position(self, route: np.ndarray, s_m: np.ndarray) -> np.ndarray:
        """Position at arc length ``s_m`` along ``route``, shape (..., 2) [m]."""
        leg = self.leg_index(route, s_m)
        start = self.vertices_m[route, leg]
        along = (s_m - self.cumulative_m[route, leg])[..., None]
        return start + along * self.direction[route, leg]

    def heading_rad(self, route: np.ndarray, s_m: np.ndarray) -> np.ndarray:
        """Track angle of the leg at ``s_m``, radians clockwise from north."""
        d = self.direction[route, self.leg_index(route, s_m)]
        return np.arctan2(d[..., 0], d[..., 1])

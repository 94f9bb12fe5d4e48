"""Map of a route network: routes, waypoints, resources."""

from __future__ import annotations

from matplotlib.axes import Axes

from deconflict.airspace.network import Network

MAX_NAMED_ROUTES = 12
"""Above this many routes the map is a city: routes in one thin colour with no legend entry
each, no direction arrows, and only vertiports named (waypoint names would cover it)."""


def plot_network(network: Network, ax: Axes) -> Axes:
    """Draw routes (with flight direction), waypoints and resources in the local frame [km]."""
    resources = set(network.resource_ids)
    origins = {r.origin for r in network.routes}
    destinations = {r.destination for r in network.routes}
    city = len(network.routes) > MAX_NAMED_ROUTES
    colors = [f"C{k}" for k in range(10)]
    for k, route in enumerate(network.routes):
        xy = route.xy_m / 1000.0
        if city:
            label = f"routes ({len(network.routes)})" if k == 0 else None
            ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", lw=0.8, alpha=0.6, label=label)
            continue
        ax.plot(xy[:, 0], xy[:, 1], "-", color=colors[k % 10], lw=2, label=f"route {route.id}")
        for a, b in zip(xy[:-1], xy[1:], strict=True):
            mid = (a + b) / 2
            ax.annotate(
                "",
                xy=mid + (b - a) * 0.05,
                xytext=mid,
                arrowprops={"arrowstyle": "->", "color": colors[k % 10], "lw": 1.5},
            )
    size = 4 if city else 11
    for wp in network.waypoints.values():
        x, y = wp.x_m / 1000.0, wp.y_m / 1000.0
        if wp.id in resources:
            ax.plot(x, y, "s", ms=size, mfc="none", mec="crimson", mew=1 if city else 2)
        endpoint = wp.id in origins or wp.id in destinations
        if city and not endpoint:
            continue
        marker = "^" if wp.id in origins else ("v" if wp.id in destinations else "o")
        ax.plot(x, y, marker, color="0.3", ms=6)
        ax.annotate(wp.id, (x, y), xytext=(6, 6), textcoords="offset points", fontsize=9)
    ax.plot([], [], "s", ms=size, mfc="none", mec="crimson", mew=2, label="resource")
    ax.plot([], [], "^", color="0.3", label="origin")
    ax.plot([], [], "v", color="0.3", label="destination")
    ax.set_aspect("equal")
    ax.set_xlabel("east [km]")
    ax.set_ylabel("north [km]")
    ax.set_title(f"{network.name}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return ax

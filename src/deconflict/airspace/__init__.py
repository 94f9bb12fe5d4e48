"""Airspace: waypoints, routes, resources, network files and built-in scenarios."""

from deconflict._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "load_network": "files",
        "network_to_dict": "files",
        "parse_network": "files",
        "save_network": "files",
        "AircraftPerformance": "network",
        "Network": "network",
        "Resource": "network",
        "Route": "network",
        "Waypoint": "network",
        "builtin_scenarios": "scenarios",
        "load_scenario": "scenarios",
    },
)

"""Airspace: waypoints, routes, resources, network files and built-in scenarios."""

from deconflict.airspace.files import load_network, network_to_dict, parse_network, save_network
from deconflict.airspace.network import AircraftPerformance, Network, Resource, Route, Waypoint
from deconflict.airspace.scenarios import builtin_scenarios, load_scenario

__all__ = [
    "AircraftPerformance",
    "Network",
    "Resource",
    "Route",
    "Waypoint",
    "builtin_scenarios",
    "load_network",
    "load_scenario",
    "network_to_dict",
    "parse_network",
    "save_network",
]

"""Simulation: traffic state, exact separation, and the batched simulator."""

from deconflict._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "Approach": "kernel",
        "SpeedUpdate": "kernel",
        "accelerate": "kernel",
        "closest_approach": "kernel",
        "RouteTable": "routes",
        "LEVELS": "separation",
        "SeparationMonitor": "separation",
        "StepPaths": "separation",
        "Episode": "state",
        "SimConfig": "config",
        "ON_MAC_MODES": "config",
        "SimResult": "simulator",
        "Simulator": "simulator",
        "Trajectories": "simulator",
        "AIRBORNE": "state",
        "ARRIVED": "state",
        "WAITING": "state",
        "Controls": "state",
        "DecisionHook": "state",
        "TrafficState": "state",
    },
)

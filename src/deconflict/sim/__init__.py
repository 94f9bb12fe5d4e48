"""Simulation: traffic state, exact separation, and the batched simulator."""

from deconflict.sim.kernel import Approach, SpeedUpdate, accelerate, closest_approach
from deconflict.sim.routes import RouteTable
from deconflict.sim.separation import LEVELS, SeparationMonitor, StepPaths
from deconflict.sim.simulator import Episode, SimConfig, SimResult, Simulator, Trajectories
from deconflict.sim.state import AIRBORNE, ARRIVED, WAITING, Controls, DecisionHook, TrafficState

__all__ = [
    "AIRBORNE",
    "ARRIVED",
    "LEVELS",
    "WAITING",
    "Approach",
    "Controls",
    "DecisionHook",
    "Episode",
    "RouteTable",
    "SeparationMonitor",
    "SimConfig",
    "SimResult",
    "Simulator",
    "SpeedUpdate",
    "StepPaths",
    "TrafficState",
    "Trajectories",
    "accelerate",
    "closest_approach",
]

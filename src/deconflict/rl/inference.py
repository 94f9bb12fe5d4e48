"""``--tactical marl``: the learned policy as a tactical method, and the shipped model."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from deconflict.airspace.network import Network
from deconflict.errors import InputError
from deconflict.rl.model import MarlPolicy, load_model
from deconflict.sim.simulator import SimConfig
from deconflict.sim.state import HookFactory
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import PolicyHookFactory
from deconflict.tactical.registry import TacticalOptions

SHIPPED_MODEL = "marl-c10.pt"
"""File name of the policy shipped inside the package (``deconflict/rl/models/``)."""


def shipped_model_path() -> Path:
    """Path of the shipped policy file."""
    with resources.as_file(resources.files("deconflict.rl") / "models" / SHIPPED_MODEL) as p:
        return Path(p)


def build_marl(options: TacticalOptions, network: Network, sim: SimConfig) -> HookFactory | None:
    """Hook factory of the learned policy (the shipped one unless ``options.model``)."""
    path = options.model or shipped_model_path()
    net, spec, _ = load_model(path)
    if options.detection != spec.detection:
        raise InputError(
            f"model was trained with --detection {spec.detection}; evaluating it with "
            f"--detection {options.detection} would feed it inputs it never saw "
            f"(pass --detection {spec.detection}, or train a model for {options.detection})",
            source=str(path),
        )
    detector = IntruderDetector(network, spec.detection, spec.range_m, spec.k_max)
    return PolicyHookFactory(MarlPolicy(net, spec), detector, network.aircraft, ceiling="max")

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

SHIPPED_MODELS = (
    "marl-c7",
    "marl-c7-paper",
    "marl-c10",
    "marl-c10-s1",
    "marl-c10-s2",
)
"""Policies shipped inside the package (``deconflict/rl/models/<name>.pt``), the default first;
``--model <name>`` picks one of them."""
SHIPPED_MODEL = f"{SHIPPED_MODELS[0]}.pt"
"""File name of the default shipped policy."""


def shipped_model_path(name: str | None = None) -> Path:
    """Path of a shipped policy file (the default one unless ``name``)."""
    file = f"{name}.pt" if name else SHIPPED_MODEL
    with resources.as_file(resources.files("deconflict.rl") / "models" / file) as p:
        return Path(p)


def resolve_model(model: Path | str | None) -> Path:
    """The policy file of ``--model``: a path, the name of a shipped policy, or None (default)."""
    if model is None:
        return shipped_model_path()
    path = Path(model)
    if not path.exists() and str(model) in SHIPPED_MODELS:
        return shipped_model_path(str(model))
    return path


def build_marl(options: TacticalOptions, network: Network, sim: SimConfig) -> HookFactory | None:
    """Hook factory of the learned policy (the default shipped one unless ``options.model``)."""
    path = resolve_model(options.model)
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

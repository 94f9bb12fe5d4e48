"""``--tactical marl``: the learned policy as a tactical method, and the shipped model.

No torch at import: :mod:`deconflict.methods` names :func:`build_marl` in its table, and
commands that only list or resolve models (``SHIPPED_MODELS``, :func:`resolve_model`) should
not pay for it, so :mod:`deconflict.rl.model` loads only when a policy is built.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from deconflict.airspace.network import Network
from deconflict.errors import InputError
from deconflict.sim.simulator import SimConfig
from deconflict.sim.state import HookFactory
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.options import TacticalOptions

SHIPPED_MODELS = (
    "marl-wide",
    "marl-c7",
    "marl-c7-paper",
    "marl-c7-capped",
    "marl-c7-capped-vf",
    "marl-c10",
    "marl-c10-s1",
    "marl-c10-s2",
    "marl-city",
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
    if not path.is_file() and str(model) in SHIPPED_MODELS:  # a folder of that name is no model
        return shipped_model_path(str(model))
    return path


def build_marl(options: TacticalOptions, network: Network, sim: SimConfig) -> HookFactory | None:
    """Hook factory of the learned policy (the default shipped one unless ``options.model``)."""
    # torch loads here, not at import: a plain ``simulate`` imports this module (through
    # deconflict.methods) and never builds a learned policy
    from deconflict.rl.model import MarlHookFactory, MarlPolicy, load_model

    path = resolve_model(options.model)
    net, spec, _ = load_model(path)
    if options.detection != spec.detection:
        raise InputError(
            f"model was trained with --detection {spec.detection}; evaluating it with "
            f"--detection {options.detection} would feed it inputs it never saw "
            f"(pass --detection {spec.detection}, or train a model for {options.detection})",
            source=str(path),
        )
    if options.observation_range_m != spec.range_m:
        raise InputError(
            f"model was trained with an observation range of {spec.range_m:g} m; evaluating it "
            f"with --obs-range {options.observation_range_m:g} would feed it inputs it never saw "
            f"(pass --obs-range {spec.range_m:g}, or train a model with that range)",
            source=str(path),
        )
    if (sim.decision_interval_s, sim.dt_s) != (spec.decision_interval_s, spec.dt_s):
        raise InputError(
            f"model was trained deciding every {spec.decision_interval_s:g} s with a "
            f"{spec.dt_s:g} s step; this run decides every {sim.decision_interval_s:g} s with a "
            f"{sim.dt_s:g} s step (pass --decision-interval {spec.decision_interval_s:g} "
            f"--dt {spec.dt_s:g})",
            source=str(path),
        )
    detector = IntruderDetector(network, spec.detection, spec.range_m, spec.k_max)
    return MarlHookFactory(MarlPolicy(net, spec), detector, network.aircraft, ceiling="max")

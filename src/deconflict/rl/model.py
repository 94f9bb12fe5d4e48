"""Model files of the learned policy: save, load with checks, and the inference policy.

A model file is a ``torch.save`` dictionary of plain values and tensors, read
with ``weights_only=True`` (no pickled code, no torch warnings). It records
the observation feature set, the detection mode and range, the normalisation
scales and the network sizes, so that a model is never applied to inputs it
was not trained on.
"""

from __future__ import annotations

import dataclasses
import io
import pickle
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from deconflict.airspace.network import AircraftPerformance
from deconflict.errors import InputError
from deconflict.folders import atomic_write_bytes
from deconflict.rl.inputs import InputBuilder
from deconflict.rl.network import AttentionActorCritic, NetworkConfig
from deconflict.rl.observations import (
    FEATURE_SET,
    INTRUDER_FEATURES,
    OWN_FEATURES,
    Features,
    Scales,
    build_features,
)
from deconflict.sim import Episode
from deconflict.sim.state import Controls, DecisionHook, TrafficState
from deconflict.tactical.detection import IntruderDetector
from deconflict.tactical.policy import (
    Advisory,
    Observation,
    PolicyHook,
    PolicyHookFactory,
    advisory_targets,
)

MODEL_FORMAT = "deconflict-marl-model-v1"
"""Format tag of model files."""


@dataclasses.dataclass(frozen=True)
class PolicySpec:
    """What a trained network expects: inputs, detection, scales."""

    detection: str
    """Intruder detection mode the policy was trained with."""
    range_m: float
    """Observation range [m]."""
    k_max: int
    """Intruders observed per ownship."""
    scales: Scales
    """Feature normalisation."""
    network: NetworkConfig
    """Network sizes."""
    decision_interval_s: float = 5.0
    """Decision interval the policy was trained at [s] (files written before it was recorded
    were all trained at the default, 5 s)."""
    dt_s: float = 1.0
    """Integration step of the training simulator [s] (likewise 1 s for older files)."""


def save_model(
    path: Path, net: AttentionActorCritic, spec: PolicySpec, extra: dict[str, Any] | None = None
) -> None:
    """Write a model file (atomically: a crash never leaves half a file)."""
    data = {
        "format": MODEL_FORMAT,
        "feature_set": FEATURE_SET,
        "own_features": list(OWN_FEATURES),
        "intruder_features": list(INTRUDER_FEATURES),
        "detection": spec.detection,
        "range_m": spec.range_m,
        "k_max": spec.k_max,
        "scales": dataclasses.asdict(spec.scales),
        "network": dataclasses.asdict(spec.network),
        "decision_interval_s": spec.decision_interval_s,
        "dt_s": spec.dt_s,
        "state_dict": {k: v.detach().clone() for k, v in net.state_dict().items()},
        "extra": extra or {},
    }
    atomic_torch_save(path, data)


def atomic_torch_save(path: Path, data: dict[str, Any]) -> None:
    """``torch.save`` of ``data`` into ``path`` so that a kill leaves the old file or the new
    one, never half (written to a temporary file, fsynced, renamed)."""
    buffer = io.BytesIO()
    torch.save(data, buffer)
    atomic_write_bytes(Path(path), buffer.getvalue())


def load_model(path: Path) -> tuple[AttentionActorCritic, PolicySpec, dict[str, Any]]:
    """Read a model file, checking that it is one and that its inputs match this code.

    Raises:
        InputError: missing, corrupt, another format, or trained for other features.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("model file not found", source=str(path))
    data = read_torch_file(path, "model file")
    if not isinstance(data, dict) or data.get("format") != MODEL_FORMAT:
        raise InputError(
            f"not a deconflict model file (expected format '{MODEL_FORMAT}')", source=str(path)
        )
    if (
        data.get("feature_set") != FEATURE_SET
        or tuple(data.get("own_features", ())) != OWN_FEATURES
        or tuple(data.get("intruder_features", ())) != INTRUDER_FEATURES
    ):
        raise InputError(
            f"model was trained for observation features '{data.get('feature_set')}' "
            f"{data.get('own_features')} / {data.get('intruder_features')}, but this version uses "
            f"'{FEATURE_SET}' {list(OWN_FEATURES)} / {list(INTRUDER_FEATURES)}: retrain it "
            "with `deconflict train`",
            source=str(path),
        )
    try:
        spec = PolicySpec(
            detection=str(data["detection"]),
            range_m=float(data["range_m"]),
            k_max=int(data["k_max"]),
            scales=Scales(**data["scales"]),
            network=NetworkConfig(**data["network"]),
            decision_interval_s=float(data.get("decision_interval_s", 5.0)),
            dt_s=float(data.get("dt_s", 1.0)),
        )
        net = AttentionActorCritic(spec.network)
        net.load_state_dict(data["state_dict"])
    except (KeyError, TypeError, RuntimeError) as exc:
        raise InputError(
            f"model file is incomplete or inconsistent: {exc}", source=str(path)
        ) from exc
    check_finite(data["state_dict"], path)
    net.eval()
    return net, spec, dict(data.get("extra", {}))


def read_torch_file(path: Path, what: str) -> Any:
    """``torch.load`` of a file of plain values and tensors, never running pickled code.

    Raises:
        InputError: one line saying why the file cannot be read (corrupt, truncated, or
            holding pickled objects other than tensors, which are refused and never run).
    """
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        found = re.search(r"GLOBAL ([\w.]+)", str(exc))
        if found is None:  # torch's text is advice about weights_only; keep only the detail
            detail = [
                line.strip()
                for line in str(exc).splitlines()
                if line.strip()
                and not line.startswith(("Weights only load failed", "Please file", "Check the"))
            ]
            raise InputError(
                f"not a readable {what}, corrupt or truncated "
                f"({detail[0][:200] if detail else 'unpickling failed'})",
                source=str(path),
            ) from None
        what_is = f" ({found.group(1)})" if found else ""
        raise InputError(
            f"refused: this {what} holds pickled Python objects{what_is}, not only weights; "
            "it was not loaded (nothing in it ran). Use a file written by deconflict",
            source=str(path),
        ) from None
    except Exception as exc:  # torch raises many types for a corrupt file
        raise InputError(
            f"not a readable {what}, corrupt or truncated ({_first_line(exc)})", source=str(path)
        ) from None


def _first_line(exc: BaseException) -> str:
    """``Type: first line of the message`` (torch's messages run to paragraphs)."""
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0][:200] if lines else ''}"


def check_finite(state: dict[str, Any], path: Path) -> None:
    """Every floating tensor of ``state`` is finite (a NaN weight makes every action NaN).

    Raises:
        InputError: naming the first tensor with NaN or infinite entries.
    """
    for name, value in state.items():
        if (
            isinstance(value, torch.Tensor)
            and value.is_floating_point()
            and not bool(torch.isfinite(value).all())
        ):
            bad = int((~torch.isfinite(value)).sum())
            raise InputError(
                f"model weights '{name}' hold {bad} NaN or infinite value(s): the model is "
                "broken (a diverged training run?); use another model file",
                source=str(path),
            )


class MarlPolicy:
    """The learned shared policy as a :class:`~deconflict.tactical.policy.TacticalPolicy`.

    Acts greedily (most probable action) unless ``sample`` is set.
    """

    def __init__(
        self,
        net: AttentionActorCritic,
        spec: PolicySpec,
        sample: bool = False,
        generator: torch.Generator | None = None,
    ) -> None:
        self.net, self.spec, self.sample, self.generator = net, spec, sample, generator

    def act(self, observation: Observation) -> np.ndarray:
        """Advisories −Δv / hold / +Δv for every due aircraft, shape (batch, n_max)."""
        out = np.full(observation.due.shape, Advisory.HOLD, dtype=np.int8)
        if not observation.due.any():
            return out
        feats = build_features(observation, self.spec.scales)
        due = observation.due
        out[due] = self.act_inputs(Features(feats.own[due], feats.intruders[due], feats.mask[due]))
        return out

    def act_inputs(self, features: Features) -> np.ndarray:
        """Advisories of the aircraft whose inputs are ``features`` (one row each), (m,) [int8]."""
        with torch.no_grad():
            logits = self.net.logits(
                torch.from_numpy(features.own),
                torch.from_numpy(features.intruders),
                torch.from_numpy(features.mask),
            )
            if self.sample:
                action = torch.multinomial(torch.softmax(logits, -1), 1, generator=self.generator)
                action = action[:, 0]
            else:
                action = logits.argmax(-1)
        # Actions 0, 1, 2 are exactly Advisory.SLOW_DOWN, HOLD, SPEED_UP.
        return action.numpy().astype(np.int8)


class MarlHook(PolicyHook):
    """The learned policy as a decision hook: the advisories of :class:`PolicyHook` driving a
    :class:`MarlPolicy` (the same numbers), with the inputs of every airborne aircraft from one
    compiled pass (:class:`~deconflict.rl.inputs.InputBuilder`) instead of the tactical
    observation and :func:`~deconflict.rl.observations.build_features`."""

    policy: MarlPolicy

    def __init__(
        self,
        policy: MarlPolicy,
        detector: IntruderDetector,
        aircraft: AircraftPerformance,
        ceiling: str = "max",
    ) -> None:
        """Args as :class:`PolicyHook`'s; ``detector`` is built with the policy's detection."""
        super().__init__(policy, detector, aircraft, ceiling)
        self.inputs = InputBuilder(detector, policy.spec.scales)

    def decide(self, state: TrafficState) -> np.ndarray:
        """The advisory of every airborne aircraft, in ``state.airborne``'s order, shape
        (airborne,) [:class:`~deconflict.tactical.policy.Advisory`]: the policy's choice on
        the compiled inputs (greedy, or sampled by a sampling policy). A study that counts,
        compares or forces decisions overrides this and keeps the rest (advisories to
        commanded speeds) as it is."""
        return self.policy.act_inputs(self.inputs(state).features)

    def __call__(self, t_s: float, state: TrafficState) -> Controls | None:
        """Commanded speeds of every airborne aircraft (NaN = keep)."""
        air = state.airborne
        if not air.any():
            return None
        advisories = np.full(state.shape, Advisory.HOLD, dtype=np.int8)
        advisories[air] = self.decide(state)
        targets = advisory_targets(
            advisories, air, state.target_mps, state.cruise_mps, self.aircraft, self.ceiling
        )
        return Controls(target_speed_mps=targets)


@dataclasses.dataclass(frozen=True)
class MarlHookFactory(PolicyHookFactory):
    """A :class:`~deconflict.tactical.policy.PolicyHookFactory` of a :class:`MarlPolicy` that
    gives each batch one :class:`MarlHook` (the same advisories, from the compiled inputs)."""

    def __call__(
        self, episodes: Sequence[Episode], seeds: Sequence[np.random.SeedSequence]
    ) -> list[DecisionHook]:
        """One hook for the batch."""
        if not isinstance(self.policy, MarlPolicy):
            raise TypeError(f"MarlHookFactory needs a MarlPolicy, got {type(self.policy).__name__}")
        return [MarlHook(self.policy, self.detector, self.aircraft, self.ceiling)]

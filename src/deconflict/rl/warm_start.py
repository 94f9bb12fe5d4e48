"""Warm start (``deconflict train --init-model NAME|FILE``): a run that begins from the
weights of a trained policy instead of random ones.

The run keeps the initial policy's observation settings: its detection, range, intruder
count, decision timing and network width must equal the run's, and the run adopts its
feature scales. Scales only normalise the inputs, and a network fed inputs scaled
differently from those it learnt on is not the policy it was; evaluation applies a model
with its own scales in the same way (:func:`deconflict.rl.inference.build_marl`). So a
policy trained on ``icm-paper-v1`` can be fine-tuned on a mixture whose networks have other
route lengths. The optimiser starts fresh (its moments belong to another run), and the
run's own random state is unchanged, so two warm runs with one seed are the same run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

from deconflict.errors import InputError
from deconflict.folders import atomic_write_text
from deconflict.rl.inference import SHIPPED_MODELS, resolve_model
from deconflict.rl.model import PolicySpec, load_model, save_model


def init_model_file(name: str) -> Path:
    """The file of ``--init-model``: a shipped policy's name or a path (must exist)."""
    path = resolve_model(name)
    if not path.is_file():
        raise InputError(
            "--init-model: no such model file or shipped policy (shipped: "
            f"{', '.join(SHIPPED_MODELS)})",
            source=str(path),
        )
    return path


def file_sha256(path: Path) -> str:
    """SHA-256 of a model file (recorded with the run, so its start can be traced)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def adopt(spec: PolicySpec, name: str) -> tuple[PolicySpec, dict[str, Any]]:
    """The run's policy spec with the initial model's scales, and that model's weights.

    Raises:
        InputError: the initial model observes or decides differently from the run (the
            field, both values and the option that sets it are named).
    """
    path = init_model_file(name)
    net, init, _ = load_model(path)
    checks = (
        ("detection", init.detection, spec.detection, "--detection"),
        ("observation range [m]", init.range_m, spec.range_m, "range_m"),
        ("intruders observed", init.k_max, spec.k_max, "k_max"),
        ("decision interval [s]", init.decision_interval_s, spec.decision_interval_s,
         "--decision-interval"),
        ("integration step [s]", init.dt_s, spec.dt_s, "--dt"),
        ("network", init.network, spec.network, "width and --ppo separate_critic"),
    )  # fmt: skip
    for what, theirs, ours, option in checks:
        if theirs != ours:
            raise InputError(
                f"--init-model was trained with {what} {theirs}, this run uses {ours}: a warm "
                f"start needs the same inputs and network (set {option} to match, or start "
                "from random weights)",
                source=str(path),
            )
    state = {k: v.detach().clone() for k, v in net.state_dict().items()}
    return dataclasses.replace(spec, scales=init.scales), state


def score_start(trainer: Any) -> None:
    """Score the initial policy of a warm run (a :class:`~deconflict.rl.train.Trainer` at
    update 0) on its selection tables before any update, and keep it as ``best.pt``, so that
    ``best.pt`` is never worse there than the policy the run began from; the score goes to
    ``start_eval.json``. Evaluation is deterministic, so a run killed before its first
    checkpoint scores it again alike."""
    start = trainer.evaluate(log=False)
    trainer.best_score = start["eval_score"]
    save_model(trainer.out / "best.pt", trainer.selected, trainer.spec, trainer._model_extra())
    atomic_write_text(trainer.out / "start_eval.json", json.dumps(start, indent=2) + "\n")

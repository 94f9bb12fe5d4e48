"""Parsing of ``deconflict train``'s text options: capacities, seed lists, ``key=value``
overrides, and the checks of a resumed run's folder."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from deconflict.checks import SEED, Range
from deconflict.errors import InputError


def one_capacity(text: str, option: str = "--capacity") -> int | None:
    if text.lower() == "none":
        return None
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"{option} must be an integer or 'none' (got '{text}')") from None
    if value < 1:
        raise InputError(f"{option} must be >= 1 (got {value})")
    return value


def parse_capacity(text: str) -> int | None | tuple[int | None, ...]:
    """``10``, ``none``, or a mix like ``5,7,9,none`` (the pool is split evenly among them)."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise InputError("--capacity is empty: give an integer, 'none', or a list like 5,7,none")
    values = tuple(one_capacity(p) for p in parts)
    return values[0] if len(values) == 1 else values


def parse_capacities(text: str, option: str) -> tuple[int | None, ...]:
    """A list of capacities like ``7,none`` (at least one, no duplicates)."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise InputError(f"{option} is empty: give capacities like 7,none")
    values = tuple(one_capacity(p, option) for p in parts)
    if len(set(values)) != len(values):
        raise InputError(f"{option} names a capacity twice (got '{text}')")
    return values


SEED_COUNT = Range(1, 1000)
"""Allowed ``--seeds N``."""


def parse_seed_list(text: str, first: int) -> list[int]:
    """``--seeds``: ``N`` (N seeds from ``first`` on) or a list like ``0,3,7``.

    Raises:
        InputError: not a count or a list of seeds, or a seed given twice.
    """
    parts = [p.strip() for p in text.split(",") if p.strip()]
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise InputError(
            f"--seeds takes a count N or a list of seeds like 0,1,2 (got '{text}')"
        ) from None
    if not values:
        raise InputError("--seeds is empty: give a count N or a list of seeds like 0,1,2")
    if len(values) == 1 and "," not in text:
        SEED_COUNT.check("--seeds N", values[0])
        return list(range(first, first + values[0]))
    twice = sorted({v for v in values if values.count(v) > 1})
    if twice:
        raise InputError(f"--seeds lists seed {twice[0]} twice: give each seed once")
    for v in values:
        SEED.check("--seeds", v)
    return values


def parse_overrides(cls: type, items: list[str], option: str) -> dict[str, Any]:
    """``NAME=VALUE`` pairs for fields of the dataclass ``cls``, converted to each field's type."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    defaults = cls()
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or name not in fields:
            raise InputError(
                f"{option} takes NAME=VALUE with NAME one of {', '.join(fields)} (got '{item}')"
            )
        default = getattr(defaults, name)
        text = text.strip()
        try:
            if isinstance(default, bool):
                if text.lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                value: Any = text.lower() in ("true", "1")
            elif default is None or text.lower() == "none":
                value = None if text.lower() == "none" else float(text)
            else:
                value = type(default)(text)
        except ValueError:
            kind = {bool: "true or false", int: "an integer", float: "a number"}.get(
                type(default), "a number or none"
            )
            raise InputError(f"{option} {name} must be {kind} (got '{text}')") from None
        out[name] = value
    return out


def check_resume(resume: Path, reward: list[str] | None, ppo: list[str] | None) -> None:
    """``--resume DIR`` names a training run folder and sets up nothing new."""
    if reward or ppo:
        raise InputError("--reward and --ppo set up a new run; a resumed run keeps its own")
    if not (resume / "config.json").is_file():
        raise InputError("not a training run directory (no config.json)", source=str(resume))


def resumed_config(resume: Path, config_cls: Any) -> Any:
    """The :class:`~deconflict.rl.train.TrainConfig` saved in ``resume/config.json``."""
    path = resume / "config.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(
            f"cannot read the run's configuration ({exc}): the folder is damaged; start a new "
            "run with --out",
            source=str(path),
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("train"), dict):
        raise InputError("not a training run configuration (no 'train' table)", source=str(path))
    try:
        return config_cls.from_json(data["train"])
    except InputError as exc:
        raise InputError(
            f"{exc}; the folder is damaged or from another version", source=str(path)
        ) from None

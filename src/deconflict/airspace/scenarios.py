"""Built-in scenarios shipped inside the package, and name-or-path resolution."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from deconflict.airspace.files import load_network
from deconflict.airspace.network import Network
from deconflict.errors import InputError

_PACKAGE = "deconflict.airspace"


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    folder = resources.files(_PACKAGE) / "scenarios"
    return sorted(
        p.name.removesuffix(".toml")
        for p in folder.iterdir()
        if p.name.endswith(".toml") and not p.name.endswith(".demand.toml")
    )


def load_scenario(name_or_path: str | Path) -> Network:
    """Load a built-in scenario by name, or a network file by path."""
    text = str(name_or_path)
    if text in builtin_scenarios():
        with resources.as_file(resources.files(_PACKAGE) / "scenarios" / f"{text}.toml") as p:
            return load_network(p)
    path = Path(text)
    if path.suffix == ".toml" or path.exists():
        return load_network(path)
    raise InputError(
        f"unknown scenario '{text}': give a built-in name ({', '.join(builtin_scenarios())}) "
        "or the path of a network .toml file"
    )


def safety_constants_path(name_or_path: str | Path) -> Path | None:
    """The measured P(MAC|NMAC) file stored with a scenario, if it has one.

    A built-in scenario ships ``<name>.pmac.json`` beside its ``.toml`` (written by
    ``deconflict experiment pmac``); a network file may have ``<stem>.pmac.json`` beside it.
    """
    text = str(name_or_path)
    if text in builtin_scenarios():
        path = Path(str(resources.files(_PACKAGE) / "scenarios" / f"{text}.pmac.json"))
    else:
        path = Path(text).with_suffix(".pmac.json")
    return path if path.is_file() else None


def demand_model_path(name_or_path: str | Path) -> Path | None:
    """The OD demand model stored with a scenario, if it has one.

    A built-in scenario may ship ``<name>.demand.toml`` beside its ``.toml`` (an
    origin-destination matrix and a time-of-day profile, :mod:`deconflict.demand.od`); a
    network file may have ``<stem>.demand.toml`` beside it.
    """
    text = str(name_or_path)
    if text in builtin_scenarios():
        path = Path(str(resources.files(_PACKAGE) / "scenarios" / f"{text}.demand.toml"))
    else:
        path = Path(text).with_suffix(".demand.toml")
    return path if path.is_file() else None

"""Reading nested TOML tables into dataclasses: unknown keys and wrong types named, relative
file names resolved, None left out on writing (used by
:mod:`deconflict.experiments.experiment`)."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

from deconflict.errors import InputError


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The data of a TOML file; a missing, unreadable or invalid file is an
    :class:`InputError` naming it (``what``: what the messages call it)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{what} does not exist", source=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the {what}: {exc}", source=str(path)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", source=str(path)) from None


def relative_to(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """Relative file names of an experiment file (network, demand files, model) are relative
    to the file's folder."""

    def fix(name: Any) -> Any:
        if isinstance(name, str) and not Path(name).is_absolute() and (folder / name).exists():
            return str(folder / name)
        return name

    out = dict(data)
    if isinstance(out.get("scenario"), str) and out["scenario"].endswith(".toml"):
        out["scenario"] = fix(out["scenario"])
    for section, key in (("demand", "files"), ("tactical", "model")):
        table = out.get(section)
        if isinstance(table, dict) and key in table:
            value = table[key]
            table = {
                **table,
                key: [fix(v) for v in value] if isinstance(value, list) else fix(value),
            }
            out[section] = table
    return out


def drop_none(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: drop_none(v) for k, v in value.items() if v is not None}
    return value


def section(name: str, cls: Any, data: Any, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise InputError(f"[{name}] must be a table of keys (got {type(data).__name__})")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    known = [*fields, *extra]
    defaults = cls()
    for key, value in data.items():
        if key not in known:
            raise InputError(
                f"unknown key '{key}' in [{name}]: use one of {', '.join(sorted(known))}"
            )
        if key in fields:
            default = getattr(defaults, key)
            if default is None:  # judge by the annotation, e.g. "int | None"
                kind = str(fields[key].type).split("|")[0].strip()
                default = {"int": 0, "float": 0.0, "str": "", "Path": ""}.get(kind)
            check_type(f"[{name}] {key}", default, value)
    return dict(data)


def check_type(where: str, default: Any, value: Any) -> None:
    """A value of the default's kind (an int where a float is expected is fine)."""
    if default is None or value is None:
        return
    kinds: tuple[type, ...]
    if isinstance(default, bool):
        kinds, word = (bool,), "true or false"
    elif isinstance(default, int):
        kinds, word = (int,), "an integer"
    elif isinstance(default, float):
        kinds, word = (int, float), "a number"
    elif isinstance(default, str):
        kinds, word = (str,), "a string"
    else:
        return
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        raise InputError(f"{where} must be {word} (got {value!r})")

"""A network's file representation written as compact, hand-readable TOML (one line per
waypoint, route and resource), checked to read back to the same data.

``tomli_w`` writes every waypoint as its own sub-table; this layout is the one the shipped
``icm-paper-v1.toml`` uses, so built networks (:mod:`deconflict.airspace.build`) read like it.
"""

from __future__ import annotations

import json
import re
import tomllib
from typing import Any

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else json.dumps(key, ensure_ascii=False)


def _value(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON escapes are TOML basic-string escapes
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)  # Python's shortest round-trip repr is valid TOML
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if not value:
        return "{}"
    return "{ " + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + " }"


def network_toml(data: dict[str, Any]) -> str:
    """``data`` (a network's file representation) as compact TOML: one line per waypoint,
    route and resource, as the hand-written ``icm-paper-v1.toml`` is laid out."""
    lines = [f"name = {_value(data['name'])}"]
    if "description" in data:
        lines.append(f"description = {_value(data['description'])}")
    if "origin" in data:
        lines.append(f"origin = {_value(data['origin'])}")
    for table in ("aircraft", "waypoints", "routes", "resources"):
        lines += ["", f"[{table}]"]
        lines += [f"{_key(k)} = {_value(v)}" for k, v in data.get(table, {}).items()]
    text = "\n".join(lines) + "\n"
    if tomllib.loads(text) != data:
        raise AssertionError("network_toml wrote a file that reads back differently")
    return text

"""Lazy package namespaces (PEP 562): a package's public names load their module on first use.

``import deconflict.metrics.basis`` runs ``deconflict/metrics/__init__.py`` first; if that
imported every submodule eagerly, a command needing one constant would pay for scipy, pandas
and numba. With :func:`attach`, ``from deconflict.metrics import summarize`` still works, and
imports ``deconflict.metrics.summary`` only then.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Any


def attach(
    package: str, exports: dict[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """``__getattr__``, ``__dir__`` and ``__all__`` of ``package``, whose public name ``n``
    lives in submodule ``exports[n]``."""

    def __getattr__(name: str) -> Any:
        sub = exports.get(name)
        if sub is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{sub}"), name)
        setattr(sys.modules[package], name, value)  # later lookups skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted(set(exports) | set(vars(sys.modules[package])))

    return __getattr__, __dir__, sorted(exports)

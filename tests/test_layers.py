"""The package's layers and import cycles (issue 5): imports go one way, and none go round.

Every module's imports are read with ``ast`` — at the top, inside functions and under
``TYPE_CHECKING`` alike, since a lazy import is a dependency all the same — and resolved to
the module that defines the imported name, through the lazy package namespaces of
:func:`deconflict._lazy.attach`. The layer order is read from the package docstring, so the
documented order and the checked one cannot drift apart.
"""

from __future__ import annotations

import ast
import textwrap
from collections.abc import Iterable
from pathlib import Path

import pytest

import deconflict

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "deconflict"

Graph = dict[str, set[str]]
"""Module name -> names of the package's modules it imports."""


def module_files(root: Path, package: str) -> dict[str, Path]:
    """Every module of ``package`` under ``root`` (a source folder), by dotted name."""
    modules = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def lazy_exports(tree: ast.Module) -> dict[str, str]:
    """Public name -> submodule of a package ``__init__`` built with ``attach(__name__, {...})``."""
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and len(node.args) == 2):
            continue
        func = node.func
        name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)
        table = node.args[1]
        if name == "attach" and isinstance(table, ast.Dict):
            return {
                k.value: v.value
                for k, v in zip(table.keys, table.values, strict=True)
                if isinstance(k, ast.Constant) and isinstance(v, ast.Constant)
            }
    return {}


def _owner(name: str, modules: Iterable[str]) -> str | None:
    """The longest module name that ``name`` is or lies inside (``a.b.C`` -> ``a.b``)."""
    known = set(modules)
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in known:
            return candidate
    return None


def _imported(module: str, is_package: bool, tree: ast.Module) -> Iterable[tuple[str, str | None]]:
    """(module imported from, name imported or None) of every import statement in ``tree``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                here = module.split(".") if is_package else module.split(".")[:-1]
                anchor = here[: len(here) - (node.level - 1)]
                base = ".".join([*anchor, *([base] if base else [])])
            for alias in node.names:
                yield base, alias.name


def import_graph(root: Path, package: str) -> Graph:
    """Which of ``package``'s modules each of its modules imports (lazily or not)."""
    files = module_files(root, package)
    trees = {m: ast.parse(p.read_text(encoding="utf-8"), str(p)) for m, p in files.items()}
    exports = {m: lazy_exports(t) for m, t in trees.items() if files[m].name == "__init__.py"}
    graph: Graph = {}
    for module, tree in trees.items():
        targets = set()
        for base, name in _imported(module, files[module].name == "__init__.py", tree):
            if name is not None and f"{base}.{name}" in files:
                target = f"{base}.{name}"  # from pkg import submodule
            elif name is not None and name in exports.get(base, {}):
                target = f"{base}.{exports[base][name]}"  # through a lazy namespace
            else:
                target = _owner(base, files)
            if target is not None and target != module:
                targets.add(target)
        graph[module] = targets
    return graph


def cycles(graph: Graph) -> list[list[str]]:
    """The import cycles of ``graph``: its strongly connected components of more than one
    module (Tarjan), each sorted, and any module that imports itself."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph.get(v, ()):
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def parse_layers(doc: str) -> list[set[str]]:
    """The layers of a docstring's arrow line, lowest first:
    ``a → b → {c, d} → e`` -> ``[{a}, {b}, {c, d}, {e}]`` (the line may wrap)."""
    lines = doc.splitlines()
    start = next(i for i, line in enumerate(lines) if "→" in line)
    chain = []
    for line in lines[start:]:
        if not line.strip():
            break
        chain.append(line.strip())
    return [
        {name.strip() for name in part.strip().strip("{}").split(",")}
        for part in " ".join(chain).rstrip(".").split("→")
    ]


def layer_of(module: str, package: str, layers: list[set[str]]) -> int:
    """Index of ``module``'s layer; -1 for the bottom one: top-level modules the chain does not
    name (``units``, ``errors``, ...) and the package's own ``__init__``."""
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else ""
    for i, layer in enumerate(layers):
        if top in layer:
            return i
    return -1


def layer_violations(
    graph: Graph, package: str, layers: list[set[str]], packages: set[str]
) -> list[str]:
    """Imports that go up the layers, or across between two parts of the same layer, and
    subpackages the chain does not place (``packages``: names of the subpackages)."""
    named = set().union(*layers)
    found = [f"{package}.{p} has no layer: add it to the chain" for p in sorted(packages - named)]
    for a in sorted(graph):
        for b in sorted(graph[a]):
            la, lb = layer_of(a, package, layers), layer_of(b, package, layers)
            if lb > la:
                found.append(f"{a} -> {b}: imports upward (layer {la} -> {lb})")
            elif la == lb >= 0 and a.split(".")[1] != b.split(".")[1]:
                found.append(f"{a} -> {b}: imports across layer {la}")
    return found


def subpackages(root: Path, package: str) -> set[str]:
    """Names of the direct subpackages of ``package``."""
    return {p.parent.name for p in (root / package).glob("*/__init__.py")}


# --- the package itself ---------------------------------------------------------------


@pytest.fixture(scope="module")
def graph() -> Graph:
    return import_graph(SRC, PACKAGE)


def test_the_docstring_places_every_subpackage():
    layers = parse_layers(deconflict.__doc__ or "")
    assert {"airspace", "sim", "rl", "cli"} <= set().union(*layers)
    assert set().union(*layers) >= subpackages(SRC, PACKAGE)


def test_no_import_cycles(graph):
    assert cycles(graph) == []


def test_imports_go_down_the_layers(graph):
    layers = parse_layers(deconflict.__doc__ or "")
    assert layer_violations(graph, PACKAGE, layers, subpackages(SRC, PACKAGE)) == []


def test_the_graph_sees_lazy_and_function_level_imports(graph):
    # the CLI imports its heavy layers inside command functions; they count all the same
    assert "deconflict.experiments.study" in graph["deconflict.cli.experiment"]
    assert "deconflict.rl.model" in graph["deconflict.rl.inference"]  # torch, when needed


# --- the checker, on a package made to break the rules --------------------------------


BAD = {
    "bad/__init__.py": (
        '"""Layers, lowest first:\n\n    low → {mid,\n    side} → high\n\nMore text.\n"""\n'
    ),
    "bad/units.py": "X = 1\n",
    "bad/low/__init__.py": (
        "from bad._lazy import attach\n"
        "__getattr__, __dir__, __all__ = attach(__name__, {'Thing': 'a'})\n"
    ),
    "bad/low/a.py": (
        "from bad import units\n"
        "class Thing: ...\n"
        "def f():\n"
        "    from bad.high.b import g  # lazy, and upward\n"
        "    return g\n"
    ),
    "bad/mid/__init__.py": "",
    "bad/mid/m.py": (
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..side import s  # across\n"
    ),
    "bad/side/__init__.py": "",
    "bad/side/s.py": "",
    "bad/high/__init__.py": "",
    "bad/high/b.py": "from bad.low import Thing\ndef g(): return Thing\n",
    "bad/extra/__init__.py": "",
    "bad/_lazy.py": "def attach(name, table): ...\n",
}


@pytest.fixture
def bad_root(tmp_path: Path) -> Path:
    for name, text in BAD.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(textwrap.dedent(text))
    return tmp_path


def test_the_checker_resolves_lazy_namespaces_relative_and_nested_imports(bad_root):
    g = import_graph(bad_root, "bad")
    assert g["bad.high.b"] == {"bad.low.a"}  # `from bad.low import Thing` -> where Thing lives
    assert g["bad.low.a"] == {"bad.units", "bad.high.b"}
    assert g["bad.mid.m"] == {"bad.side.s"}
    assert g["bad.low"] == {"bad._lazy"}


def test_the_checker_finds_a_lazy_cycle(bad_root):
    assert cycles(import_graph(bad_root, "bad")) == [["bad.high.b", "bad.low.a"]]
    assert cycles({"x": {"x"}}) == [["x"]]
    assert cycles({"x": {"y"}, "y": {"z"}, "z": set()}) == []


def test_the_checker_finds_upward_and_sideways_imports_and_unplaced_packages(bad_root):
    g = import_graph(bad_root, "bad")
    layers = parse_layers(ast.get_docstring(ast.parse(BAD["bad/__init__.py"])) or "")
    assert layers == [{"low"}, {"mid", "side"}, {"high"}]
    assert layer_violations(g, "bad", layers, subpackages(bad_root, "bad")) == [
        "bad.extra has no layer: add it to the chain",
        "bad.low.a -> bad.high.b: imports upward (layer 0 -> 2)",
        "bad.mid.m -> bad.side.s: imports across layer 1",
    ]

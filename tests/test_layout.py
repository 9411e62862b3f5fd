"""The package's static import graph has no cycle.

Every ``import`` and ``from ... import`` of every module under ``cosim/`` counts, those
under ``if TYPE_CHECKING:`` and inside functions included (a cycle hidden in a function is
still a cycle a reader has to hold in their head, and one a refactoring can turn into an
import error). ``from . import name`` is an edge to the module ``name`` where it is one,
else to the package.
"""

from __future__ import annotations

import ast
from pathlib import Path

from cosim.engine.plan import strong_components

PACKAGE = Path(__file__).resolve().parent.parent / "cosim"


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    mods = modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                    base = ".".join(up + ([node.module] if node.module else []))
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                           for a in node.names]
            for target in targets:
                while target not in mods and "." in target:
                    target = target.rpartition(".")[0]
                if target in mods and target != name:
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of more than one module (the plan's Tarjan, which the
    exchange order uses on outputs)."""
    return [group for group in strong_components({m: sorted(g) for m, g in graph.items()})
            if len(group) > 1]


def test_the_static_import_graph_has_no_cycle():
    graph = import_graph()
    assert len(graph) > 50 and any(graph.values())  # it did read the package
    assert cycles(graph) == []


def test_a_cycle_is_found():
    """The check itself on a graph with one cycle through three modules."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]

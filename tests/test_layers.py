"""The import graph: no circles, and no lower layer importing a higher one (imports for type hints only, under
`if TYPE_CHECKING`, do not count)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from hiercpg import ROOT_DIR

PACKAGE = ROOT_DIR / "hiercpg"

LAYERS = (
    ("hiercpg.log", "hiercpg.math", "hiercpg.cli", "hiercpg.overrides"),
    ("hiercpg.sim",),
    ("hiercpg.cpg", "hiercpg.policies", "hiercpg.terrain"),
    ("hiercpg.envs",),
    ("hiercpg.rl",),
    ("hiercpg.tasks",),
)
"""Lowest first; a module may import its own layer's and lower layers' modules (the tools above all of them:
train.py, play.py, the experiments, export, bench, ...). The package root (`hiercpg`: paths) sits below all."""


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT_DIR).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _imports(path: Path) -> set[str]:
    """The hiercpg modules a file imports at run time, function-level imports included."""
    found: set[str] = set()

    class Visitor(ast.NodeVisitor):
        def visit_If(self, node: ast.If) -> None:
            if not (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"):
                self.generic_visit(node)

        def visit_Import(self, node: ast.Import) -> None:
            found.update(a.name for a in node.names if a.name.startswith("hiercpg"))

        def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
            if node.module and node.module.startswith("hiercpg"):
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    found.add(full if full in MODULES else node.module)

    Visitor().visit(ast.parse(path.read_text()))
    return found


GRAPH = {name: _imports(path) for name, path in MODULES.items()}


def _layer(module: str) -> int | None:
    for rank, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return rank
    return None if module != "hiercpg" else -1


def test_no_import_circle() -> None:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def visit(module: str) -> None:  # Tarjan's strongly connected components
        index[module] = low[module] = len(index)
        stack.append(module)
        for target in GRAPH.get(module, ()):
            if target not in MODULES:
                continue
            if target not in index:
                visit(target)
                low[module] = min(low[module], low[target])
            elif target in stack:
                low[module] = min(low[module], index[target])
        if low[module] == index[module]:
            component = []
            while (top := stack.pop()) != module:
                component.append(top)
            if component:
                circles.append([module, *component])

    for module in MODULES:
        if module not in index:
            visit(module)
    assert circles == []


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _layer(m) is not None))
def test_no_layer_imports_a_higher_one(module: str) -> None:
    rank = _layer(module)
    higher = sorted(t for t in GRAPH[module] if (_layer(t) is None and t != "hiercpg") or (_layer(t) or 0) > rank)
    assert higher == [], f"{module} imports {higher}"


def test_the_check_sees_imports() -> None:
    assert "hiercpg.envs.legged_env" in GRAPH["hiercpg.envs.descending_env"]
    assert "hiercpg.rl.policy" in GRAPH["hiercpg.tasks.hierarchy"]
    assert _layer("hiercpg.experiments.common") is None and _layer("hiercpg.sim.simulation") == 1

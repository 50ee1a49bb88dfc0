"""The package's shape holds: subpackages without cycles, few loose modules, none long, and
composition rather than deep inheritance (ROS stays in its adapters: test_layering.py).  Read
from the sources, nothing imported."""
from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

from conftest import ROOT

PACKAGE = ROOT / "gmam_planner"
MAX_LINES = 450
MAX_LOOSE_MODULES = 4


def _modules() -> dict[str, tuple[Path, ast.Module]]:
    """Every module of the package, by its dotted name below gmam_planner ("" for __init__)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = (path, ast.parse(path.read_text()))
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name][0].name == "__init__.py"


def _imports(name: str) -> list[str]:
    """Absolute names of what module ``name`` imports (a module, or a name in one), at any
    depth, ``if TYPE_CHECKING:`` blocks included."""
    tree = MODULES[name][1]
    here = name.split(".") if name else []
    base = here if _is_package(name) else here[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                target = ".".join(["gmam_planner", *base[: len(base) - (node.level - 1)],
                                   *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            out += [f"{target}.{alias.name}" for alias in node.names]
    return out


def _subpackage(dotted: str) -> str | None:
    """The subpackage (or loose module) of gmam_planner that an import names, else None."""
    parts = dotted.split(".")
    if parts[0] != "gmam_planner" or len(parts) < 2:
        return None
    return parts[1]


def test_the_subpackages_import_each_other_without_cycles():
    graph = nx.DiGraph()
    for name in MODULES:
        mine = name.split(".")[0]
        for target in _imports(name):
            theirs = _subpackage(target)
            if mine and theirs and theirs != mine and theirs in {n.split(".")[0] for n in MODULES if n}:
                graph.add_edge(mine, theirs)
    assert list(nx.simple_cycles(graph)) == []


def test_few_loose_modules_and_none_long():
    loose = [n for n in MODULES if n and "." not in n and not _is_package(n)]
    assert len(loose) <= MAX_LOOSE_MODULES, loose
    long = {n or "__init__": len(path.read_text().splitlines()) for n, (path, _) in MODULES.items()
            if len(path.read_text().splitlines()) > MAX_LINES}
    assert not long, long


def _classes() -> dict[str, list[str]]:
    """Every class of the package -> the names of its bases that are classes of the package."""
    defined = {node.name for _, tree in MODULES.values() for node in ast.walk(tree) if isinstance(node,
                                                                                                  ast.ClassDef)}
    out = {}
    for _, tree in MODULES.values():
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                bases = [b.id if isinstance(b, ast.Name) else b.attr for b in node.bases
                         if isinstance(b, (ast.Name, ast.Attribute))]
                out[node.name] = [b for b in bases if b in defined]
    return out


def _depth(cls: str, classes: dict[str, list[str]]) -> int:
    return 1 + max((_depth(b, classes) for b in classes.get(cls, [])), default=0)


def test_classes_are_composed_not_stacked_by_inheritance():
    classes = _classes()
    # exceptions derive from each other by design (a CellMismatchError is a BagError)
    errors = {c for c in classes if c.endswith(("Error", "Timeout", "Terminated"))}
    mixed = {c: b for c, b in classes.items() if len(b) >= 2}
    deep = {c for c in classes if c not in errors and _depth(c, classes) >= 3}
    assert not mixed, f"classes with two or more project base classes: {mixed}"
    assert not deep, f"chains of three project classes: {sorted(deep)}"

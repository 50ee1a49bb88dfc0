"""Every public function and method of the library and the interface package has its
parameters and return type annotated (the guide's rule; a new one without is named here)."""
from __future__ import annotations

import ast
from pathlib import Path

from conftest import ROOT


def _unannotated(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not node.name.startswith("_"):
            args = node.args.posonlyargs + node.args.args + node.args.kwonlyargs
            named = [a for a in args if a.arg not in ("self", "cls")]
            if node.returns is None or any(a.annotation is None for a in named):
                out.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}")
    return out


def test_public_functions_are_annotated():
    files = sorted((ROOT / "gmam_planner").rglob("*.py")) + sorted((ROOT / "gmam_msgs_py").glob("*.py"))
    assert len(files) > 40
    assert [f for path in files for f in _unannotated(path)] == []

"""The size rules of docs/architecture.md, checked on the code: no library module over 400 lines,
no function over 60 (the planner, mission_io, the fleet and the application alike).

A module or function that grows past them fails here, naming itself, so it is split when it grows
rather than found later by a reader.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("mtusp", "mission_io", "fleet")
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60


def library_modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def _name(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else path.name


def long_functions(path: Path, limit: int = MAX_FUNCTION_LINES) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            lines = node.end_lineno - node.lineno + 1
            if lines > limit:
                found.append(f"{_name(path)}:{node.lineno} {node.name} ({lines} lines)")
    return found


def long_modules(paths, limit: int = MAX_MODULE_LINES) -> list[str]:
    found = []
    for path in paths:
        lines = len(path.read_text().splitlines())
        if lines > limit:
            found.append(f"{_name(path)} ({lines} lines)")
    return found


def test_the_library_is_found():
    modules = library_modules()
    assert len(modules) > 100
    assert ROOT / "mtusp" / "planner.py" in modules


def test_no_module_over_400_lines():
    assert long_modules(library_modules()) == []


def test_no_function_over_60_lines():
    found = [f for p in library_modules() for f in long_functions(p)]
    assert found == []


def test_the_checks_see_a_long_function_and_module(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    sample = tmp_path / "sample.py"
    sample.write_text("def long():\n" + body + "\n" + "\n" * MAX_MODULE_LINES)
    assert long_functions(sample) == [f"sample.py:1 long ({MAX_FUNCTION_LINES + 1} lines)"]
    assert long_modules([sample]) == [f"sample.py ({MAX_FUNCTION_LINES + 1 + MAX_MODULE_LINES} lines)"]
    assert long_functions(sample, limit=MAX_FUNCTION_LINES + 1) == []

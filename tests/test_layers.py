"""The layers of docs/architecture.md, enforced on the import graph drawn from the code.

Every ``import`` in every library module counts, those inside functions too (a late import is
still a dependency). The layers, lowest first:

- the plan document: ``mtusp.document``, ``mtusp.vehicle`` and what they stand on
  (``mtusp.errors``, ``mtusp.zones``, ``mtusp.variants``, and the document's parts
  ``mtusp.planfields``, ``mtusp.vehicleplan``, ``mtusp.planstats``);
- the planner (``mtusp`` but ``mtusp.app``) and ``mission_io``, side by side: the planner never
  imports mission_io, fleet or the application; mission_io imports of ``mtusp`` the plan
  document only;
- ``fleet``, which may use both; ``fleet.mock`` shares no code with ``mission_io`` (so each
  checks the other) nor with the rest of ``fleet`` but ``fleet.mock`` itself;
- ``mtusp.app`` (and ``mtusp.__main__``, its entry point), which nothing below imports.

No two modules import each other, directly or round a longer cycle.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("mtusp", "mission_io", "fleet")
DOCUMENT = frozenset({"mtusp.document", "mtusp.vehicle", "mtusp.errors", "mtusp.zones",
                      "mtusp.variants", "mtusp.schemas", "mtusp.planfields", "mtusp.vehicleplan",
                      "mtusp.planstats"})


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def library_modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            found[module_name(path)] = path
    return found


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The library module an imported name lands in (a package, a module, or a name in one)."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The library modules ``module`` imports (absolute and relative, at any depth)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[: len(base) - node.level + (1 if is_package else 0)]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            # "from x import y" also counts x itself: importing y runs x (a package's __init__) first
            names = [f"{stem}.{alias.name}" for alias in node.names] + [stem]
        for name in names:
            target = _resolve(name, modules)
            if target is not None and target != module:
                out.add(target)
    return out


def graph() -> dict[str, set[str]]:
    modules = library_modules()
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def layer_violation(importer: str, imported: str) -> str | None:
    """Why ``importer`` may not import ``imported``, or None when the layers allow it."""
    def under(name: str, package: str) -> bool:
        if package == "mtusp.app" and name == "mtusp.__main__":
            return True                     # ``python -m mtusp`` is the application's entry point
        return name == package or name.startswith(package + ".")

    if under(imported, "mtusp.app") and not under(importer, "mtusp.app"):
        return "nothing below the application imports mtusp.app"
    if importer in DOCUMENT and imported not in DOCUMENT and imported != "mtusp":
        return "the plan document stands on itself alone"
    if under(importer, "mtusp") and not under(importer, "mtusp.app"):
        if under(imported, "mission_io") or under(imported, "fleet"):
            return "the planner is pure computation: no mission_io, no fleet"
    if under(importer, "mission_io"):
        if under(imported, "fleet"):
            return "mission_io is below fleet"
        if under(imported, "mtusp") and imported not in DOCUMENT:
            return "mission_io knows the plan document, not the planner"
    if under(importer, "fleet.mock") and not under(imported, "fleet.mock"):
        if under(imported, "mission_io") or under(imported, "fleet"):
            return "the mock rover shares no code with mission_io or the rest of fleet"
    return None


def violations(edges: dict[str, set[str]]) -> list[str]:
    return sorted(f"{a} -> {b}: {why}" for a, targets in edges.items() for b in targets
                  if (why := layer_violation(a, b)) is not None)


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []
    counter = 0
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(edges.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def _package_edges(edges: dict[str, set[str]]) -> dict[str, set[str]]:
    """The graph without a package's own __init__ importing its modules (re-exports are no cycle)."""
    return {a: {b for b in targets if not (a + ".").startswith(b + ".") and not b.startswith(a + ".")}
            for a, targets in edges.items()}


def test_no_import_crosses_a_layer_upwards():
    assert violations(graph()) == []


def test_no_cycle_between_modules():
    assert cycles(_package_edges(graph())) == []


def test_the_checks_catch_what_they_forbid():
    """Each rule fires on the edge it forbids, and a cycle is found: the tests above could fail."""
    assert layer_violation("fleet.router", "mtusp.app.procs")
    assert layer_violation("mission_io.mcaplog.writer", "mtusp.cover")
    assert layer_violation("mtusp.planner", "mission_io.items")
    assert layer_violation("mission_io.convert", "fleet.keys")
    assert layer_violation("fleet.mock.vehicle", "mission_io.items")
    assert layer_violation("mtusp.document", "mtusp.planner")
    assert layer_violation("mission_io.convert", "mtusp.document") is None
    assert layer_violation("fleet.bridge", "mtusp.planner") is None
    assert layer_violation("mtusp.app.plan", "fleet.scenario") is None
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_sees_late_and_relative_imports(tmp_path):
    modules = {"pkg": tmp_path / "pkg" / "__init__.py", "pkg.a": tmp_path / "pkg" / "a.py",
               "pkg.b": tmp_path / "pkg" / "b.py", "pkg.sub": tmp_path / "pkg" / "sub" / "__init__.py",
               "pkg.sub.c": tmp_path / "pkg" / "sub" / "c.py"}
    source = {"pkg.a": "def f():\n    from pkg.b import g\n",
              "pkg.sub.c": "from ..a import f\nfrom . import c\n"}
    for name, path in modules.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(source.get(name, ""))
    assert imports_of("pkg.a", modules["pkg.a"], modules) == {"pkg.b"}
    assert imports_of("pkg.sub.c", modules["pkg.sub.c"], modules) == {"pkg.a", "pkg.sub"}


@pytest.mark.parametrize("module", ["mtusp.document", "mtusp.vehicle"])
def test_reading_a_plan_does_not_load_the_planner(module):
    """``import mtusp.document`` runs ``mtusp/__init__``: it must not pull in the planner or numba."""
    code = (f"import sys, {module}\n"
            "heavy = sorted(m for m in sys.modules if m in ('numba', 'scipy', 'mtusp.planner', 'mtusp.kernels',"
            " 'mtusp.tabu', 'mtusp.cover', 'mtusp.maps'))\n"
            "print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_the_package_still_exports_the_planner():
    import mtusp

    assert callable(mtusp.plan) and mtusp.Plan.__name__ == "Plan" and "views" in mtusp.METHODS
    with pytest.raises(AttributeError):
        mtusp.no_such_name  # noqa: B018

"""Every library module has a test file of its own whose path mirrors the module's
(mtusp/x.py -> tests/mtusp/test_x.py, mtusp/app/x.py -> tests/app/test_x.py,
fleet/mock/x.py -> tests/fleet/mock/test_x.py), so a reader finds a module's tests by its name."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("mtusp", "mission_io", "fleet")
NOT_MODULES = ("__init__.py", "__main__.py")


def mirror(module: Path) -> Path:
    """The test file that mirrors ``module`` (a path relative to the repository)."""
    parts = module.parts
    if parts[:2] == ("mtusp", "app"):
        parts = parts[1:]
    return Path("tests", *parts[:-1], f"test_{parts[-1]}")


def library_modules() -> list[Path]:
    return sorted(p.relative_to(ROOT) for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
                  if p.name not in NOT_MODULES)


def test_the_mirror_of_a_module():
    assert mirror(Path("mtusp/planner.py")) == Path("tests/mtusp/test_planner.py")
    assert mirror(Path("mtusp/app/demo.py")) == Path("tests/app/test_demo.py")
    assert mirror(Path("fleet/mock/flavours/px4.py")) == Path("tests/fleet/mock/flavours/test_px4.py")


def test_every_library_module_has_its_own_test_file():
    modules = library_modules()
    assert len(modules) > 150
    missing = [f"{m} (no {mirror(m)})" for m in modules if not (ROOT / mirror(m)).is_file()]
    assert missing == []

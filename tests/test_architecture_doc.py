"""docs/architecture.md names only what exists: every file path, module and dotted name in it.

- a path with a slash (``fleet/mapshapes.py``, ``tests/data/runlog-v1.mcap``, ``mission_io/autopilot/``)
  exists under the repository;
- a bare module file (``tabu.py``) is a module of mtusp, mission_io or fleet, or a test file;
- a dotted name (``mtusp.document.Plan``, ``fleet.mock.MockFleet.spawn``, and the short forms
  ``jit.kernel`` or ``launch.Survey`` the text uses for a module of a package) imports, attribute
  by attribute;
- a file followed by a name (``mtusp/objective.py`` ``weigh``) defines that name.
"""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
PACKAGES = ("mtusp", "mission_io", "fleet")
# The packages a short dotted name (``jit.kernel``, ``launch.Survey``) may be a module of.
SHORT_HOMES = ("mtusp", "mtusp.app", "mission_io", "mission_io.mcaplog", "mission_io.autopilot", "fleet",
               "fleet.mock")

PATH = re.compile(r"(?<![\w./-])((?:[\w-]+/)+(?:[\w.-]+\.(?:py|json|mcap|md|toml))?)(?![\w/-])")
BARE_FILE = re.compile(r"(?<![\w./-])(\w+\.py)\b")
DOTTED = re.compile(r"(?<![\w./-])((?:mtusp|mission_io|fleet)(?:\.\w+)+)")
SHORT_DOTTED = re.compile(r"`([a-z_]+(?:\.[A-Za-z_]\w*)+)(?:\(\))?`")
FILE_THEN_NAME = re.compile(r"`([\w/]+\.py)` `([A-Za-z_]\w*)")


def text() -> str:
    return DOC.read_text()


def paths(doc: str) -> set[str]:
    """Paths with a slash: files with a suffix, and directories written with a trailing slash."""
    found = set()
    for match in PATH.finditer(doc):
        path = match.group(1)
        if path.endswith("/") or "." in path.rsplit("/", 1)[-1]:
            found.add(path)
    return found


def bare_files(doc: str) -> set[str]:
    return {m.group(1) for m in BARE_FILE.finditer(doc)}


def dotted_names(doc: str) -> set[str]:
    names = {m.group(1) for m in DOTTED.finditer(doc)}
    for match in SHORT_DOTTED.finditer(doc):
        name = match.group(1)
        if not name.startswith(PACKAGES) and not name.endswith((".py", ".json", ".mcap", ".md")):
            names.add(name)
    return names


def resolve(name: str) -> object:
    """The object a dotted name stands for: the longest importable module, then attributes."""
    homes = [""] if name.startswith(PACKAGES) else [home + "." for home in SHORT_HOMES]
    for home in homes:
        parts = (home + name).split(".")
        for cut in range(len(parts), 0, -1):
            try:
                value = importlib.import_module(".".join(parts[:cut]))
            except ModuleNotFoundError:
                continue
            try:
                for attribute in parts[cut:]:
                    value = getattr(value, attribute)
            except AttributeError:
                break
            return value
    raise LookupError(f"{name} names nothing in {', '.join(homes) or 'the packages'}")


def module_files() -> set[str]:
    """The file names of the library's modules and of the tests."""
    return {path.name for package in (*PACKAGES, "tests") for path in (ROOT / package).rglob("*.py")}


def test_the_doc_names_what_the_checks_look_for():
    """The extractors find the doc's names (the tests below would pass on an empty set)."""
    doc = text()
    assert {"mtusp/params.py", "mission_io/autopilot/", "tests/test_layers.py"} <= paths(doc)
    assert {"tabu.py", "viewstate.py"} <= bare_files(doc)
    assert {"mtusp.document.Plan", "fleet.bridge", "jit.warmer"} <= dotted_names(doc)
    assert ("mtusp/objective.py", "weigh") in set(FILE_THEN_NAME.findall(doc))


def test_the_extractors_catch_a_wrong_name():
    assert paths("see `mtusp/nosuch.py` and mission_io/gone/") == {"mtusp/nosuch.py", "mission_io/gone/"}
    assert paths("the key mtusp/roster, the topic /map/grid") == set()
    assert bare_files("then `nosuch.py` runs") == {"nosuch.py"}
    with pytest.raises(LookupError):
        resolve("mtusp.document.NoSuchThing")
    with pytest.raises(LookupError):
        resolve("nosuchmodule.thing")


@pytest.mark.parametrize("path", sorted(paths(text())))
def test_every_path_exists(path):
    assert (ROOT / path).exists(), f"docs/architecture.md names {path}, which does not exist"


@pytest.mark.parametrize("name", sorted(bare_files(text())))
def test_every_bare_module_file_is_a_module(name):
    assert name in module_files(), f"docs/architecture.md names {name}: no module or test file has that name"


@pytest.mark.parametrize("name", sorted(dotted_names(text())))
def test_every_dotted_name_resolves(name):
    resolve(name)


@pytest.mark.parametrize("path,name", sorted(set(FILE_THEN_NAME.findall(text()))))
def test_a_file_defines_the_name_given_after_it(path, name):
    module = ".".join(Path(path).with_suffix("").parts)
    assert hasattr(importlib.import_module(module), name), f"{path} has no {name}"

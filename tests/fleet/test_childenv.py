"""The environment of the fleet's child processes: this checkout first on the path, MAVLink 2."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from fleet.childenv import child_env

REPO = Path(__file__).resolve().parents[2]


def test_the_checkout_goes_first_on_the_path_and_what_was_there_stays(monkeypatch):
    monkeypatch.setenv("PYTHONPATH", "/elsewhere")
    monkeypatch.delenv("MAVLINK20", raising=False)
    env = child_env()
    assert env["PYTHONPATH"].split(os.pathsep) == [str(REPO), "/elsewhere"]
    assert env["MAVLINK20"] == "1"
    assert os.environ["PYTHONPATH"] == "/elsewhere" and "MAVLINK20" not in os.environ  # a copy: ours untouched


def test_a_checkout_already_on_the_path_is_not_added_twice_and_a_given_mavlink20_is_kept(monkeypatch):
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(["/a", str(REPO)]))
    monkeypatch.setenv("MAVLINK20", "0")
    env = child_env()
    assert env["PYTHONPATH"] == os.pathsep.join(["/a", str(REPO)]) and env["MAVLINK20"] == "0"


def test_without_a_pythonpath_the_checkout_alone_is_on_it(monkeypatch):
    monkeypatch.delenv("PYTHONPATH", raising=False)
    assert child_env()["PYTHONPATH"] == str(REPO)


def test_a_child_started_elsewhere_imports_this_checkouts_fleet(monkeypatch, tmp_path):
    monkeypatch.delenv("PYTHONPATH", raising=False)
    monkeypatch.delenv("MAVLINK20", raising=False)   # other tests set it on import: child_env must
    # -S: no site-packages, so an editable install cannot supply this checkout; PYTHONPATH must
    out = subprocess.run([sys.executable, "-S", "-c", "import fleet, os; print(fleet.__file__); print(os.environ['MAVLINK20'])"],
                         cwd=tmp_path, env=child_env(), capture_output=True, text=True, timeout=60, check=True)
    where, mavlink20 = out.stdout.split()
    assert Path(where).resolve() == REPO / "fleet" / "__init__.py" and mavlink20 == "1"

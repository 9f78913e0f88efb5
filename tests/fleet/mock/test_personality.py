"""fleet.mock.personality: the mock's own flavour type, checked where it enters (spec, CLI)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fleet.mock import MockSpecError, RoverSpec
from fleet.mock.personality import Flavour, parse_flavour

ROOT = Path(__file__).resolve().parents[3]
HOME = dict(home_lat_deg=47.3977, home_lon_deg=8.5456)


def test_a_flavour_equals_its_old_string():
    assert Flavour.ARDUPILOT == "ardupilot" and Flavour.PX4 == "px4"
    assert [str(f) for f in Flavour] == ["ardupilot", "px4"]
    assert parse_flavour("px4") is Flavour.PX4 and parse_flavour(Flavour.ARDUPILOT) is Flavour.ARDUPILOT


def test_an_unknown_flavour_is_one_clear_error():
    with pytest.raises(MockSpecError) as err:
        parse_flavour("px5")
    assert str(err.value) == "flavour='px5' must be one of ardupilot, px4"


def test_the_spec_keeps_the_flavour_as_its_type_and_its_json_as_the_string():
    spec = RoverSpec(sysid=1, flavour="px4", **HOME)
    assert spec.flavour is Flavour.PX4
    assert json.loads(spec.to_json())["flavour"] == "px4"
    assert RoverSpec.from_dict(json.loads(spec.to_json())) == spec
    assert RoverSpec(sysid=1, **HOME).flavour is Flavour.ARDUPILOT


def test_the_rover_process_refuses_an_unknown_flavour_in_one_line_exit_2():
    spec = json.dumps({"sysid": 1, "flavour": "px5", **HOME})
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-m", "fleet.mock", "--spec", spec, "--no-watch-parent"],
                          capture_output=True, text=True, timeout=60, env=env, cwd=ROOT)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1] == (
        "python -m fleet.mock: error: --spec: flavour='px5' must be one of ardupilot, px4")
    assert "Traceback" not in done.stderr


def test_the_flavour_type_is_exported_with_the_spec():
    import fleet.mock

    assert fleet.mock.Flavour is Flavour and "Flavour" in fleet.mock.__all__

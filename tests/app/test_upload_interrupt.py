"""An upload cut short by Ctrl-C or SIGTERM leaves no partial mission, prints one line, exits 128 + signal.

A real ``mtusp upload`` process against a real (paced) mock rover; the signal is sent when the
process has printed its first progress line (a quarter of the items asked for by the rover),
so it lands mid-upload; the mission is then read back with pymavlink.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import pytest

import fleet.mock as mock
from mission_io.errors import MissionError
from mission_io.link import MavLink
from mission_io.protocol import download_mission
from fleet.childenv import child_env

ORIGIN = "47.397742,8.545594,488"
N_WAYPOINTS = 120


def _long_plan(tmp_path) -> str:
    """One vehicle, a zigzag of N_WAYPOINTS waypoints (about 2.4 s of upload at the mock's 20 ms an item)."""
    plan = json.loads(open("tests/data/mission_plan_small.json").read())
    wps = [[float(i % 2) * 10.0, float(i)] for i in range(N_WAYPOINTS)]
    plan["vehicles"] = [{"id": "ugv1", "waypoints": wps, "surveillance": [1, 3]}]
    length = sum(math.dist(a, b) for a, b in zip(wps, wps[1:]))
    plan["objective"] = {"makespan": length, "total": length}
    path = tmp_path / "long.json"
    path.write_text(json.dumps(plan))
    return str(path)


def _download_when_free(url: str, sysid: int, within_s: float = 12.0):
    """The vehicle's mission, once it answers (a vehicle still in an upload denies downloads)."""
    deadline = time.monotonic() + within_s
    with MavLink(url) as link:
        while True:
            try:
                return download_mission(link, sysid, timeout_s=0.5, retries=2)
            except MissionError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)


def _interrupt_upload(plan: str, url: str, *sigs: int) -> subprocess.CompletedProcess:
    proc = subprocess.Popen([sys.executable, "-m", "mtusp", "upload", plan, "--origin", ORIGIN,
                             "--vehicle", f"ugv1={url}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=child_env())
    out = []
    for line in proc.stdout:  # an event: the rover has asked for a quarter of the items
        out.append(line)
        if "ugv1: upload " in line:
            for sig in sigs:
                proc.send_signal(sig)
            break
    rest, err = proc.communicate(timeout=60)
    return subprocess.CompletedProcess(proc.args, proc.returncode, "".join(out) + rest, err)


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_an_interrupted_upload_clears_the_partial_mission_on_ardupilot(tmp_path, sig, code):
    plan = _long_plan(tmp_path)
    with mock.MockFleet.spawn([mock.RoverSpec(sysid=1, home_lat_deg=47.397742, home_lon_deg=8.545594)]) as fl:
        done = _interrupt_upload(plan, fl.rovers[0].url, sig)
        assert done.returncode == code, done.stderr
        assert "uploaded" not in done.stdout, "the signal came too late to test anything"
        assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
        assert done.stderr == (f"mtusp upload: upload interrupted by {signal.Signals(sig).name}: "
                               "ugv1 partial mission cleared\n")
        held = _download_when_free(fl.rovers[0].url, 1, within_s=2.0)  # no 8 s wait for the rover's timeout
        assert len(held.items) <= 1, f"{len(held.items)} items of a partial mission left on the vehicle"


def test_an_interrupted_upload_keeps_the_old_mission_on_px4(tmp_path):
    plan = _long_plan(tmp_path)
    spec = mock.RoverSpec(sysid=1, home_lat_deg=47.397742, home_lon_deg=8.545594, flavour="px4")
    with mock.MockFleet.spawn([spec]) as fl:
        url = fl.rovers[0].url
        first = subprocess.run([sys.executable, "-m", "mtusp", "upload", "tests/data/mission_plan_small.json",
                                "--origin", ORIGIN, "--vehicle", f"ugv1={url}", "--params-dir", str(tmp_path),
                                "--only", "ugv1"],
                               capture_output=True, text=True, env=child_env(), timeout=60)
        assert first.returncode == 0, first.stderr
        before = _download_when_free(url, 1)
        done = _interrupt_upload(plan, url, signal.SIGTERM)
        assert done.returncode == 143, done.stderr
        assert "Traceback" not in done.stderr  # (the mock PX4 has no CA_AIRFRAME: a warning says so first)
        assert done.stderr.splitlines()[-1] == "mtusp upload: upload interrupted by SIGTERM: ugv1 mission unchanged"
        after = _download_when_free(url, 1)  # once the rover's side of the transfer timed out
        assert after.items == before.items


def test_more_signals_during_the_clean_up_do_not_cut_it_short(tmp_path):
    plan = _long_plan(tmp_path)
    with mock.MockFleet.spawn([mock.RoverSpec(sysid=1, home_lat_deg=47.397742, home_lon_deg=8.545594)]) as fl:
        done = _interrupt_upload(plan, fl.rovers[0].url, signal.SIGINT, signal.SIGINT, signal.SIGTERM)
        assert done.returncode == 130, done.stderr  # the first signal decides
        assert done.stderr == "mtusp upload: upload interrupted by SIGINT: ugv1 partial mission cleared\n"
        assert len(_download_when_free(fl.rovers[0].url, 1, within_s=2.0).items) <= 1

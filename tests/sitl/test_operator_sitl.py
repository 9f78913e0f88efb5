"""The operator's fleet commands on ArduPilot Rover 4.7 SITL: ``mtusp run`` with two skid rovers (a
child process, as a user runs it), then ``pause``, ``resume``, ``home`` and ``abort`` sent over Zenoh as
``mtusp fleet`` sends them; per command the time from the command to the autopilot's HEARTBEAT
showing the new mode; for pause, each rover's stop against the bound of its speed, the command's
latency and its deceleration (:mod:`tests.sitl.stops`: HOLD cuts the throttle, a rover at 1 m/s
coasts about 0.3-0.5 m; the 0.3 m from the HOLD heartbeat this test once asked was that stop, not a
fault), then standing still. The run ends ``aborted`` and the
bridges leave the rovers holding (``--on-end hold``).

SITL instances 41 and 42 (SPEEDUP 5), stopped by PID whatever happens.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from contextlib import ExitStack

import pytest

from tests.sitl.drive import TrackRecorder, boot_skid_fleet, fleet_scenario, origin_for, start_run, wait_for, write_hall
from tests.sitl.harness import DEFAULT_HOME, skip_reason
from tests.sitl.stops import stop_of

pytestmark = pytest.mark.skipif(skip_reason() is not None, reason=skip_reason() or "")

SPEEDUP = float(os.environ.get("MTUSP_SITL_SPEEDUP", "5"))
IDS = ("ugv1", "ugv2")
STARTS = ((2.0, 2.0), (4.0, 2.0))
HOLD, AUTO, RTL = 4, 10, 11


def _mode(rec: TrackRecorder, sysid: int) -> int | None:
    hb = rec.link.heartbeat(sysid)
    return None if hb is None else hb.custom_mode


def _decel_m_s2(rec: TrackRecorder, sysid: int) -> float:
    """The deceleration limit of the rover's speed controller: ATC_DECEL_MAX, or ATC_ACCEL_MAX where it is 0."""
    from mission_io.params import VehicleParams

    got = VehicleParams(rec.link, sysid, vehicle=f"sysid {sysid}").read_many(["ATC_DECEL_MAX", "ATC_ACCEL_MAX"],
                                                                           missing_ok=True)
    decel = got["ATC_DECEL_MAX"].value if "ATC_DECEL_MAX" in got else 0.0
    return decel if decel > 0 else got["ATC_ACCEL_MAX"].value


def test_pause_resume_home_abort_on_sitl(tmp_path):
    from fleet.operator import OperatorAction, OperatorCommand, send_operator_command
    from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session

    lat, lon, alt, _ = DEFAULT_HOME
    frame = origin_for(lat, lon, alt, STARTS[0])
    yaml = write_hall(tmp_path / "map")
    listen = loopback_endpoint()
    out_dir, stdout_path = tmp_path / "run-out", tmp_path / "run.stdout"
    timings: dict[str, object] = {}
    with ExitStack() as stack:
        sitls = boot_skid_fleet(stack, (41, 42), STARTS, frame, alt, SPEEDUP)
        recs = {}
        for v, s in zip(IDS, sitls):
            recs[v] = TrackRecorder(s.urls[1], s.sysid, frame)
            stack.callback(recs[v].close)
        scenario = fleet_scenario(tmp_path / "scenario.toml", yaml, frame, list(zip(IDS, sitls)), listen,
                                  sensor_range_m=3.0, time_scale=SPEEDUP)
        proc = start_run(stack, scenario, out_dir, stdout_path)
        wait_for(lambda: all(len(r.reached) >= 2 for r in recs.values()) or proc.poll() is not None, 180,
                 "both rovers driving")
        decel = {v: _decel_m_s2(recs[v], s.sysid) for v, s in zip(IDS, sitls)}
        session = open_session(ZenohSettings(connect=(listen,)))
        stack.callback(session.close)

        def command(action: str, *vehicles: str, want: int, who=IDS):
            t0 = time.monotonic()
            reply = send_operator_command(session, OperatorCommand(OperatorAction(action), vehicles), timeout_s=15)
            t_reply = time.monotonic() - t0
            assert reply.ok, reply
            wait_for(lambda: all(_mode(recs[v], s.sysid) == want for v, s in zip(IDS, sitls) if v in who), 15,
                     f"{action}: mode {want}")
            timings[action] = {"reply_s": round(t_reply, 3), "mode_seen_s": round(time.monotonic() - t0, 3),
                               "message": reply.message}
            return reply

        sent_s = time.monotonic()
        command("pause", want=HOLD)
        time.sleep(3.0)                                     # 15 s of SITL time
        stops = {v: stop_of(v, recs[v], sent_s, time.monotonic(), SPEEDUP, HOLD) for v in IDS}
        command("resume", want=AUTO)
        command("home", "ugv2", want=RTL, who=("ugv2",))
        time.sleep(2.0)
        command("abort", want=HOLD, who=("ugv1",))
        code = proc.wait(60)
        time.sleep(2.0)
        end_modes = {v: _mode(recs[v], s.sysid) for v, s in zip(IDS, sitls)}
    log = stdout_path.read_text()
    summary = json.loads((out_dir / "summary.json").read_text())
    print(log)
    print(json.dumps({"timings": timings, "stops": {v: dataclasses.asdict(st) for v, st in stops.items()},
                      "bounds_m": {v: round(st.bound_m(), 3) for v, st in stops.items()}, "decel": decel,
                      "end_modes": end_modes}))
    assert summary["outcome"] == "aborted", summary["message"]
    assert {l["vehicle"]: l["cause"] for l in summary["losses"]} == {"ugv2": "home"}
    # paused: each stopped within what its speed, the command's latency and its stop allow, then stood still
    problems = [p for v, st in stops.items() for p in st.problems(decel[v])]
    assert not problems, (problems, stops)
    assert end_modes == {"ugv1": HOLD, "ugv2": RTL}, end_modes    # the one sent home is left driving home
    assert code is not None

"""The fleet loop end to end: mock rovers (subprocesses, MAVLink over UDP), one bridge
process per rover, real Zenoh sessions over loopback, the coordinator in this process.

Dropouts are real: SIGKILL or SIGSTOP of a rover's autopilot and bridge processes.
Coverage is checked independently from the MCAP log: the positions the rovers reported
and the waypoints they reported reaching, through ``mtusp.seen_mask``.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from contextlib import contextmanager

import numpy as np
import pytest

import mtusp
from fleet.coordinator import CoordinatorConfig
from mtusp.app.demo import depot_starts
from mtusp.app.launch import Survey
from fleet.scenario import VehicleEntry
from fleet.events import AssignmentFailed, AssignmentHeld, VehicleLost
from mtusp.grid import reachable_from_points
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from mission_io.geodesy import GeoFrame

MAP = "random-32-32-10"
R = 8.0
SPEED = 2.0
SCALE = 10.0
FLAVOUR = os.environ.get("MTUSP_TEST_FLAVOUR", "ardupilot")
FRAME = GeoFrame(47.397742, 8.545594, 488.0)


@pytest.fixture(scope="module")
def area():
    return mtusp.read_map(mtusp.bundled_map(MAP))


class Run:
    """A survey plus handles on every rover's processes, and the events seen."""

    def __init__(self, survey, mocks, ids):
        self.survey = survey
        self.mocks = dict(zip(ids, mocks))
        self.events = []
        self.hooks = []
        self.lock = threading.Lock()
        self.spy = None  # a Zenoh session of the test's own, watching the rovers' status
        self.subs = []

    def on_event(self, ev):
        with self.lock:
            self.events.append(ev)
        for hook in list(self.hooks):
            hook(ev)

    def kinds(self, kind, **match):
        """The events of type ``kind`` whose fields equal ``match``."""
        return [e for e in self.events if isinstance(e, kind) and all(getattr(e, k) == v for k, v in match.items())]

    def kill(self, v, sig=signal.SIGKILL):
        """Kill or stop the rover ``v``: its autopilot and its bridge."""
        self.survey.bridges[v].popen.send_signal(sig)
        if sig == signal.SIGSTOP:
            self.mocks[v].hang()
        else:
            self.mocks[v].kill()

    def when_reached(self, v, fraction, action, version=1):
        """Run ``action`` (once) when ``v`` reports, on Zenoh, having reached ``fraction`` of the
        waypoints of plan ``version`` (None: of whichever plan it drives): triggered by the rover's
        own progress, not by a clock."""
        from fleet import keys
        from fleet.records import VehicleStatus

        if self.spy is None:
            self.spy = open_session(ZenohSettings(connect=self.survey.zenoh.listen))
        fired = threading.Event()

        def on_status(sample):
            st = VehicleStatus.from_json(sample.payload.to_bytes())
            want = st.plan_version if version is None else version
            if fired.is_set() or st.plan_version != want or st.waypoint_reached < 0:
                return
            plans = {p.version: p.plan for p in self.survey.coordinator.plans}
            if want not in plans:
                return
            n = len(plans[want].vehicle_plan(v).waypoints)
            if st.waypoint_reached >= max(1, int(fraction * (n - 1))):
                fired.set()
                threading.Thread(target=action, daemon=True).start()
        self.subs.append(self.spy.declare_subscriber(keys.status(v), on_status))
        return fired

    def after_route_fraction(self, v, fraction, action):
        """Run ``action`` once ``v`` has reached ``fraction`` of its first route's waypoints."""
        return self.when_reached(v, fraction, action, version=1)

    def close(self):
        for sub in self.subs:
            sub.undeclare()
        if self.spy is not None:
            self.spy.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()  # its spy session: a left-open session's callback thread holds the interpreter


@contextmanager
def fleet_run(area, tmp_path, count=3, latency_ms=None, spec_kw=None, **overrides):
    from fleet.mock import MockFleet, RoverSpec

    ids = [f"ugv{i + 1}" for i in range(count)]
    specs = []
    for i, (x, y) in enumerate(depot_starts(area, count)):
        lat, lon, alt = FRAME.to_wgs84(x, y)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                               flavour=FLAVOUR, speed_m_s=SPEED, time_scale=SCALE,
                               latency_ms=(latency_ms or {}).get(ids[i], 0), **(spec_kw or {}).get(ids[i], {})))
    survey = None
    with MockFleet.spawn(specs, transport="udp") as mocks:
        try:
            vehicles = [VehicleEntry(v, r.url, r.sysid, FLAVOUR) for v, r in zip(ids, mocks.rovers)]
            settings = dict(sensor_range_m=R, plan_seconds=1.0, replan_seconds=0.3, seed=1,
                            status_timeout_s=1.5, run_timeout_s=60.0)
            lease_ms = overrides.pop("lease_ms", 1000)
            settings.update(overrides)
            survey = Survey(area, FRAME, vehicles, CoordinatorConfig(**settings), tmp_path,
                            zenoh=ZenohSettings(listen=(loopback_endpoint(),), lease_ms=lease_ms))
            with Run(survey, mocks.rovers, ids) as run:
                survey.coordinator.bus.subscribe(run.on_event)
                survey.start_bridges()
                yield run
        finally:
            if survey is not None:
                survey.close()
            for r in mocks.rovers:
                r.resume()


def log_points(path):
    """Positions reported and waypoints reported reached, per the MCAP log alone."""
    from mission_io.mcaplog import iter_records

    plans, pts = {}, []
    reached = set()
    for rec in iter_records(path):
        if rec.topic == "/plan":
            msg = json.loads(rec.data)
            plans[msg["version"]] = {v["id"]: v["waypoints"] for v in msg["plan"]["vehicles"]}
        elif rec.topic.startswith("/fleet/") and rec.topic.endswith("/status"):
            st = json.loads(rec.data)
            if st["x_m"] is not None:
                pts.append((st["x_m"], st["y_m"]))
            if st["waypoint_reached"] >= 0:
                reached.add((st["plan_version"], st["vehicle"], st["waypoint_reached"]))
    for version, v, k in reached:
        pts.extend(tuple(p) for p in plans[version][v][:k + 1])
    return np.asarray(pts, dtype=float)


def out_mcap(tmp_path):
    return tmp_path / "run.mcap"


def assert_all_seen(area, result, mcap_path, starts):
    target = reachable_from_points(area, starts)
    seen = mtusp.seen_mask(area, log_points(mcap_path), R)
    missed = int((target & ~seen).sum())
    assert missed == 0, f"{missed} reachable free cells not seen per the log"
    assert result.coverage == 1.0 and result.unseen_cells == 0


def test_sigkill_at_a_third_survivors_replan_and_everything_is_seen(area, tmp_path):
    with fleet_run(area, tmp_path) as run:
        run.after_route_fraction("ugv2", 1 / 3, lambda: run.kill("ugv2"))
        result = run.survey.run()
        out = run.survey.write_outputs("test")
    assert result.outcome == "complete", result.message
    assert [(l.vehicle, l.cause) for l in result.losses] == [("ugv2", "liveliness")]
    assert len(result.replans) == 1
    rp = result.replans[0]
    assert rp.survivors == ("ugv1", "ugv3") and rp.failed == () and rp.lost == ("ugv2",)
    assert {e.vehicle for e in run.kinds(AssignmentHeld, version=2)} == {"ugv1", "ugv3"}
    assert rp.latency_s < 5.0
    # the survivors really drove the new plan: per the log, each reached waypoints of version 2
    reached_v2 = {}
    from mission_io.mcaplog import iter_records
    for rec in iter_records(out.mcap):
        if rec.topic.startswith("/fleet/") and rec.topic.endswith("/status"):
            st = json.loads(rec.data)
            if st["plan_version"] == 2:
                reached_v2[st["vehicle"]] = max(reached_v2.get(st["vehicle"], -1), st["waypoint_reached"])
    assert set(reached_v2) == {"ugv1", "ugv3"} and min(reached_v2.values()) >= 1, reached_v2
    # the picture has one panel per plan version: two side by side
    from PIL import Image
    with Image.open(out.png) as img:
        assert img.width > 1.5 * img.height
    assert_all_seen(area, result, out.mcap, depot_starts(area, 3))
    plans = [json.loads(r.data)["version"] for r in __import__("mission_io.mcaplog", fromlist=["iter_records"])
             .iter_records(out.mcap) if r.topic == "/plan"]
    assert plans == [1, 2]


def test_sigstop_hang_is_detected_by_the_lease_and_the_rest_finish(area, tmp_path):
    stopped = {}

    with fleet_run(area, tmp_path, status_timeout_s=2.0) as run:
        def hang():
            stopped["t"] = time.monotonic_ns()
            run.kill("ugv3", signal.SIGSTOP)
        run.after_route_fraction("ugv3", 0.3, hang)
        result = run.survey.run()
        out = run.survey.write_outputs()
    assert result.outcome == "complete", result.message
    (loss,) = result.losses
    assert loss.vehicle == "ugv3" and loss.cause == "liveliness"
    detection_s = (loss.detected_ns - stopped["t"]) / 1e9
    # not before the 1 s lease can have run out; the upper bound only catches a detector that
    # never fired on the lease (a loaded machine delays it, so it is generous)
    assert 0.3 < detection_s < 8.0, detection_s
    assert_all_seen(area, result, out.mcap, depot_starts(area, 3))


def test_two_dropouts_one_after_the_other(area, tmp_path):
    with fleet_run(area, tmp_path) as run:
        run.after_route_fraction("ugv2", 0.25, lambda: run.kill("ugv2"))

        run.when_reached("ugv3", 0.2, lambda: run.kill("ugv3"), version=2)
        result = run.survey.run()
        out = run.survey.write_outputs()
    assert result.outcome == "complete", result.message
    assert [l.vehicle for l in result.losses] == ["ugv2", "ugv3"]
    assert [r.survivors for r in result.replans] == [("ugv1", "ugv3"), ("ugv1",)]
    assert_all_seen(area, result, out.mcap, depot_starts(area, 3))


def test_dropout_during_an_upload(area, tmp_path):
    # Watch ugv3's bridge's MAVLink (forwarded on Zenoh) and kill the rover when the first
    # MISSION_ITEM_INT goes out: the upload is under way and never completes. The mock asks
    # for one item per ~20 ms, as ArduPilot does, so a mission of tens of items takes far
    # longer than the kill takes to land.
    from fleet import keys
    from fleet.mavframe import unpack_mavlink

    fired = threading.Event()
    with fleet_run(area, tmp_path) as run:
        spy = open_session(ZenohSettings(connect=run.survey.zenoh.listen))

        def on_frame(sample):
            direction, _, raw = unpack_mavlink(sample.payload.to_bytes())
            msgid = int.from_bytes(raw[7:10], "little") if raw[:1] == b"\xfd" else raw[5]
            if direction == "tx" and msgid == 73 and not fired.is_set():  # MISSION_ITEM_INT
                fired.set()
                run.kill("ugv3")
        sub = spy.declare_subscriber(keys.mavlink("ugv3"), on_frame)
        try:
            result = run.survey.run()
        finally:
            sub.undeclare()
            spy.close()
    assert fired.is_set()
    assert result.outcome == "complete", result.message
    assert [l.vehicle for l in result.losses] == ["ugv3"]
    assert not run.kinds(AssignmentHeld, vehicle="ugv3")
    assert run.kinds(AssignmentFailed, vehicle="ugv3", version=1)
    assert result.replans[0].survivors == ("ugv1", "ugv2")
    assert {e.vehicle for e in run.kinds(AssignmentHeld, version=2)} == {"ugv1", "ugv2"}
    assert_all_seen(area, result, out_mcap(tmp_path), depot_starts(area, 3))


def test_last_rover_lost_gives_a_clear_report(area, tmp_path):
    with fleet_run(area, tmp_path, count=2) as run:
        # each at a fraction of whichever plan it drives: the first loss replans the other
        run.when_reached("ugv1", 0.2, lambda: run.kill("ugv1"), version=None)
        run.when_reached("ugv2", 0.35, lambda: run.kill("ugv2"), version=None)
        result = run.survey.run()
    assert result.outcome == "no_vehicle_left"
    assert {l.vehicle for l in result.losses} == {"ugv1", "ugv2"}
    assert 0 < result.unseen_cells < result.target_cells
    assert f"{result.unseen_cells} reachable free cells remain unseen" in result.message
    assert "every vehicle was lost" in result.summary_lines()[0]


def test_late_and_duplicate_liveliness_delete_cause_no_second_replan(area, tmp_path):
    # Status silence (1 s) beats the lease (2.5 s): the lease's DELETE comes late; a stray
    # token under the same key comes and goes meanwhile (Zenoh sends the key's DELETE once the
    # last token under it is gone, so that is the lease's). The rover hangs early so that the
    # survivors are still driving when the lease runs out.
    with fleet_run(area, tmp_path, status_timeout_s=1.0, lease_ms=2500) as run:
        endpoint = run.survey.zenoh.listen[0]
        stray = open_session(ZenohSettings(connect=(endpoint,)))
        try:
            def hang():
                run.kill("ugv2", signal.SIGSTOP)

            def on_lost(ev):
                if isinstance(ev, VehicleLost) and ev.vehicle == "ugv2":
                    tok = stray.liveliness().declare_token("mtusp/fleet/ugv2/alive")
                    threading.Timer(0.2, tok.undeclare).start()
            run.after_route_fraction("ugv2", 0.1, hang)
            run.hooks.append(on_lost)
            result = run.survey.run()
        finally:
            stray.close()
    assert result.outcome == "complete", result.message
    (loss,) = result.losses
    assert loss.cause == "silence"
    assert len(result.replans) == 1
    assert result.ignored_signals.count(("ugv2", "liveliness")) >= 1


def test_autopilot_killed_alone_bridge_reports_heartbeat_lost(area, tmp_path):
    with fleet_run(area, tmp_path, count=2) as run:
        run.after_route_fraction("ugv2", 0.3, lambda: run.mocks["ugv2"].kill())
        result = run.survey.run()
        bridge_alive = run.survey.bridges["ugv2"].alive()
    assert result.outcome == "complete", result.message
    (loss,) = result.losses
    assert loss.vehicle == "ugv2" and loss.cause in ("heartbeat", "liveliness")
    assert bridge_alive  # the bridge itself never went away


def test_rooms_cut_off_by_the_loss_are_reported_not_replanned_forever(tmp_path):
    # Two rooms with no door: ugv2 alone can see the east room; once it is lost the
    # survivors finish the west room and the run says what cannot be reached any more.
    free = np.ones((12, 25), dtype=bool)
    free[:, 12] = False
    rooms = mtusp.from_array(free, name="two-rooms")
    starts = [(0.5, 0.5), (13.5, 0.5)]
    from fleet.mock import MockFleet, RoverSpec

    specs = []
    for i, (x, y) in enumerate(starts):
        lat, lon, alt = FRAME.to_wgs84(x, y)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                               speed_m_s=SPEED, time_scale=SCALE))
    with MockFleet.spawn(specs) as mocks:
        vehicles = [VehicleEntry(f"ugv{r.sysid}", r.url, r.sysid) for r in mocks.rovers]
        cfg = CoordinatorConfig(sensor_range_m=4.0, plan_seconds=0.5, replan_seconds=0.2, run_timeout_s=60.0)
        with Survey(rooms, FRAME, vehicles, cfg, tmp_path, mcap=False) as survey:
            with Run(survey, mocks.rovers, ["ugv1", "ugv2"]) as run:
                survey.coordinator.bus.subscribe(run.on_event)
                run.after_route_fraction("ugv2", 0.1, lambda: run.kill("ugv2"))
                survey.start_bridges()
                result = survey.run()
    assert result.outcome == "incomplete", result.message
    assert result.unreachable_cells == 0 and result.unseen_cells > 0
    assert f"{result.unseen_cells} of them cannot be reached by any surviving rover" in result.message
    west = free.copy()
    west[:, 12:] = False
    assert not (west & ~result.seen).any()  # the survivor saw all of its own room

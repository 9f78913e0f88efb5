"""The coordinator's Zenoh link over real loopback sessions: typed values in, plans and events out."""

import json
import threading
import time

import pytest

from fleet import keys
from fleet.mavframe import pack_mavlink
from fleet.events import VehicleLost, event_from_json
from fleet.link import FleetLink
from fleet.records import VehicleStatus
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session


class Inbox:
    def __init__(self):
        self.items = []
        self.cond = threading.Condition()

    def put(self, *item):
        with self.cond:
            self.items.append(item)
            self.cond.notify_all()

    def wait(self, n, timeout=10.0):
        with self.cond:
            assert self.cond.wait_for(lambda: len(self.items) >= n, timeout), self.items
            return list(self.items)


@pytest.fixture
def link_and_peer():
    endpoint = loopback_endpoint()
    statuses, alive, frames = Inbox(), Inbox(), Inbox()
    link = FleetLink(ZenohSettings(listen=(endpoint,)), on_status=statuses.put, on_alive=alive.put,
                     on_mavlink=frames.put)
    link.open()
    peer = open_session(ZenohSettings(connect=(endpoint,)))
    try:
        deadline = time.monotonic() + 10
        while not list(peer.info.peers_zid()):
            assert time.monotonic() < deadline, "sessions did not connect"
            time.sleep(0.02)
        time.sleep(0.3)  # let the subscriptions reach the peer
        yield link, peer, statuses, alive, frames
    finally:
        peer.close()
        link.close()


def test_statuses_liveliness_and_mavlink_arrive_decoded(link_and_peer):
    link, peer, statuses, alive, frames = link_and_peer
    st = VehicleStatus("ugv1", 1, 123, x_m=1.5, y_m=2.5, heartbeat_fresh=True)
    peer.put(keys.status("ugv1"), b"not json")  # dropped, with a warning
    peer.put(keys.status("ugv1"), st.to_json())
    ((got, received_ns),) = statuses.wait(1)
    assert got == st and received_ns <= time.monotonic_ns()
    token = peer.liveliness().declare_token(keys.alive("ugv1"))
    assert alive.wait(1)[0][:2] == ("ugv1", True)
    token.undeclare()
    assert alive.wait(2)[1][:2] == ("ugv1", False)
    peer.put(keys.mavlink("ugv1"), pack_mavlink("tx", b"\xfd\x09", 77))
    assert frames.wait(1) == [("ugv1", "tx", b"\xfd\x09", 77)]  # the order of RunLog.mavlink


def test_events_and_plans_go_out_as_json(link_and_peer):
    link, peer, *_ = link_and_peer
    got = Inbox()
    subs = [peer.declare_subscriber(k, lambda s: got.put(str(s.key_expr), s.payload.to_bytes()))
            for k in (keys.EVENTS, keys.PLAN)]
    try:
        # the subscriptions have reached the link once a probe declared after them does (in order)
        routed = threading.Event()
        probe = peer.declare_subscriber("probe/route", lambda s: routed.set())
        deadline = time.monotonic() + 20
        while not routed.wait(0.05):
            assert time.monotonic() < deadline, "the peer's subscriptions never reached the link"
            link.session.put("probe/route", b"")
        probe.undeclare()
        ev = VehicleLost(vehicle="ugv2", cause="liveliness", detail="liveliness token gone", t_s=1.0)
        link.publish_event(ev)
        link.publish_plan(version=3, reason="dropout", plan_json={"vehicles": []})
        received = dict(got.wait(2))  # by key: each subscriber's callback runs on its own thread
    finally:
        for s in subs:
            s.undeclare()
    assert sorted(received) == sorted([keys.EVENTS, keys.PLAN])
    assert event_from_json(received[keys.EVENTS]) == ev
    assert json.loads(received[keys.PLAN]) == {"version": 3, "reason": "dropout", "plan": {"vehicles": []}}


def test_a_closed_link_publishes_nothing_and_closes_twice():
    link = FleetLink(ZenohSettings(listen=(loopback_endpoint(),)), on_status=print, on_alive=print)
    link.publish_event(VehicleLost(vehicle="a", cause="silence"))  # not open: nothing, no error
    link.open()
    link.close()
    link.close()
    assert link.session is None


def test_mavlink_frames_reach_the_run_log_byte_for_byte(tmp_path):
    import numpy as np

    import mtusp
    from fleet.recorder import RunRecorder
    from mission_io.mcaplog import RunLog, iter_records, topics

    endpoint = loopback_endpoint()
    raw = bytes([0xFD, 0, 0, 0, 3, 1, 1, 0, 0, 0, 0xAA, 0xBB])
    with RunLog(tmp_path / "run.mcap") as log:
        recorder = RunRecorder(log, mtusp.from_array(np.ones((2, 2), bool)))
        link = FleetLink(ZenohSettings(listen=(endpoint,)), on_status=print, on_alive=print,
                         on_mavlink=recorder.mavlink)
        link.open()
        peer = open_session(ZenohSettings(connect=(endpoint,)))
        try:
            deadline = time.monotonic() + 10
            while topics.mavlink("ugv1") not in log.counts:
                assert time.monotonic() < deadline, "no frame logged"
                peer.put(keys.mavlink("ugv1"), pack_mavlink("rx", raw, 1234))
                time.sleep(0.1)
        finally:
            peer.close()
            link.close()
    first = next(iter_records(tmp_path / "run.mcap", [topics.mavlink("ugv1")]))
    assert first.mavlink_bytes() == raw and first.log_time_ns == 1234 and first.decoded()["direction"] == "rx"

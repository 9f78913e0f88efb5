"""Replay publishes the recorded messages on Zenoh, in order, with scaled timing; all arrive."""

from __future__ import annotations

import json
import math
import threading
import time

import pytest

from fleet.mavframe import unpack_mavlink
from fleet.replay import ReplayError, replay, replay_attachment_time_ns, zenoh_key
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from mission_io.mcaplog import RunLog

T0 = 1_700_000_000_000_000_000
MS = 1_000_000
VEHICLES = ("ugv1", "ugv2", "ugv3")
# A one-vehicle plan of 1 m; replay publishes it as the log holds it.
PLAN = {"vehicles": [{"id": "ugv1", "waypoints": [[0.5, 0.5], [1.5, 0.5]], "surveillance": [1]}],
        "sensor_range": 5.0, "alpha": 1.0, "objective": {"makespan": 1.0, "total": 1.0}}


def _logged_plans(path):
    from mission_io.mcaplog import iter_records

    return [r.decoded() for r in iter_records(path, ["/plan"])]


@pytest.fixture
def recorded(tmp_path):
    """A 1 s recording: 3 rovers at 10 Hz, 2 raw frames each per status, a dropout, 2 plans."""
    path = tmp_path / "run.mcap"
    sent = []  # (mcap topic, payload dict) in log-time order
    with RunLog(path) as log:
        log.plan(PLAN, 0, "initial", t_ns=T0)
        sent.append(("/plan", None))
        log.map({"type": "FeatureCollection", "features": []}, t_ns=T0)
        for k in range(10):
            for v in VEHICLES:
                t = T0 + (k + 1) * 100 * MS
                status = {"vehicle": v, "time_ns": t, "x_m": float(k)}
                log.status(v, status, t_ns=t)
                log.fix(v, 59.0, 18.0, 0.0, t_ns=t)
                log.mavlink(v, "rx", bytes([0xFD, 0, 0, 0, k, 1, 1, 0, 0, 0, 0xAA, 0xBB]), t_ns=t)
                log.mavlink(v, "tx", bytes([0xFE, 0, k, 255, 0, 0, 0x11, 0x22]), t_ns=t)
                sent.append((f"/fleet/{v}/status", status))
            if k == 5:
                log.event("dropout", t_ns=T0 + 650 * MS, vehicle="ugv3")
                sent.append(("/events", {"kind": "dropout", "time_ns": T0 + 650 * MS, "vehicle": "ugv3"}))
                log.plan(PLAN, 1, "replan after ugv3 lost", t_ns=T0 + 660 * MS)
                sent.append(("/plan", None))
    plans = iter(_logged_plans(path))  # the plan messages as logged
    sent = [(t, next(plans) if m is None else m) for t, m in sent]
    assert [m["reason"] for t, m in sent if t == "/plan"] == ["initial", "replan after ugv3 lost"]
    return path, sent


@pytest.fixture
def zenoh_pair():
    """(listening subscriber session, endpoint, replaying session connected to it), closed afterwards."""
    endpoint = loopback_endpoint()
    sub_session = open_session(ZenohSettings(listen=(endpoint,)))
    pub_session = None
    try:
        pub_session = open_session(ZenohSettings(connect=(endpoint,)))
        deadline = time.monotonic() + 10
        while not list(pub_session.info.peers_zid()):
            assert time.monotonic() < deadline, "zenoh sessions did not connect"
            time.sleep(0.02)
        yield sub_session, endpoint, pub_session
    finally:
        if pub_session is not None:
            pub_session.close()
        sub_session.close()


def routed(sub_session, pub_session, timeout=10.0) -> None:
    """Wait until subscriptions declared on ``sub_session`` so far have reached ``pub_session``.

    Declarations travel in order over one link: once a probe subscriber declared now receives
    a probe put by the other side, every earlier subscription has arrived too. (An event to
    wait on, not a sleep.)
    """
    got = threading.Event()
    sub = sub_session.declare_subscriber("probe/route", lambda s: got.set())
    try:
        deadline = time.monotonic() + timeout
        while not got.wait(0.02):
            assert time.monotonic() < deadline, "subscription never reached the publishing session"
            pub_session.put("probe/route", b"")
    finally:
        sub.undeclare()


class Collector:
    def __init__(self, session, key="mtusp/**"):
        self.samples = []  # (key, payload bytes, attachment bytes, monotonic receive time)
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(key, self._on)

    def _on(self, sample):
        with self._lock:
            self.samples.append((str(sample.key_expr), sample.payload.to_bytes(),
                                 sample.attachment.to_bytes() if sample.attachment is not None else b"",
                                 time.monotonic()))

    def wait_for(self, n, timeout=10.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                if len(self.samples) >= n:
                    break
            time.sleep(0.01)
        time.sleep(0.1)  # anything beyond n would show up now
        with self._lock:
            return list(self.samples)

    def close(self):
        self._sub.undeclare()


def test_replay_publishes_every_status_event_and_plan_in_order_with_scaled_timing(recorded, zenoh_pair):
    path, sent = recorded
    sub_session, _, pub_session = zenoh_pair
    col = Collector(sub_session)
    try:
        routed(sub_session, pub_session)
        started = time.monotonic()
        result = replay(path, pub_session, speed=2.0)
        got = col.wait_for(len(sent))
    finally:
        col.close()
    assert result.messages == len(sent) and not result.stopped
    assert [(k, json.loads(p)) for k, p, _, _ in got] == [(zenoh_key(t), m) for t, m in sent]
    stamps = [replay_attachment_time_ns(a) for _, _, a, _ in got]
    assert stamps == sorted(stamps) and stamps[0] == T0 and stamps[-1] == T0 + 1000 * MS
    # 1.0 s recorded at speed 2 -> at least 0.5 s; each message no earlier than its scaled time
    # (a loaded machine may take longer: no upper bound is a property of the replay)
    assert result.wall_s >= 0.5
    for (_, _, _, received), stamp in zip(got, stamps):
        assert received - started >= (stamp - T0) / 2e9 - 0.005
    assert result.per_key["mtusp/fleet/ugv3/status"] == 10 and result.per_key["mtusp/events"] == 1


def test_replay_of_raw_mavlink_gives_the_bridge_framing_byte_for_byte(recorded, zenoh_pair):
    path, _ = recorded
    sub_session, _, pub_session = zenoh_pair
    col = Collector(sub_session, "mtusp/fleet/ugv2/mavlink")
    try:
        routed(sub_session, pub_session)
        result = replay(path, pub_session, speed=math.inf, topics=["/mavlink/ugv2"])
        got = col.wait_for(20)
    finally:
        col.close()
    assert result.messages == 20 and len(got) == 20
    frames = [unpack_mavlink(p) for _, p, _, _ in got]
    assert frames[0] == ("rx", T0 + 100 * MS, bytes([0xFD, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0xAA, 0xBB]))
    assert frames[1] == ("tx", T0 + 100 * MS, bytes([0xFE, 0, 0, 255, 0, 0, 0x11, 0x22]))
    assert frames[-1][2] == bytes([0xFE, 0, 9, 255, 0, 0, 0x11, 0x22])


def test_replay_refuses_what_it_cannot_replay(recorded, zenoh_pair):
    path, _ = recorded
    _, _, pub_session = zenoh_pair
    with pytest.raises(ReplayError, match="/fleet/ugv1/fix has no Zenoh key"):
        replay(path, pub_session, topics=["/fleet/ugv1/fix"])
    with pytest.raises(ReplayError, match="speed 0"):
        replay(path, pub_session, speed=0)
    with pytest.raises(ReplayError, match="no replayable topic"):
        replay(path, pub_session, topics=["/map*"])


def test_stop_ends_a_replay_early(recorded, zenoh_pair):
    path, sent = recorded
    sub_session, _, pub_session = zenoh_pair
    stop = threading.Event()
    seen = []

    def on(sample):  # stop once a few messages have arrived: an event, not a timer
        seen.append(sample)
        if len(seen) >= 3:
            stop.set()

    sub = sub_session.declare_subscriber("mtusp/**", on)
    try:
        routed(sub_session, pub_session)
        result = replay(path, pub_session, speed=1.0, stop=stop)
    finally:
        sub.undeclare()
    assert result.stopped and 3 <= result.messages < len(sent)


def test_liveliness_tokens_follow_the_recorded_heartbeat(tmp_path, zenoh_pair):
    import zenoh

    path = tmp_path / "alive.mcap"
    fresh = {"ugv1": [True] * 8, "ugv2": [True, True, False, False, True, True, True, True],
             "ugv3": [True, True, True]}  # ugv3's bridge dies after its third status
    with RunLog(path) as log:
        for k in range(8):
            for v, states in fresh.items():
                if k < len(states):
                    log.status(v, {"vehicle": v, "heartbeat_fresh": states[k]}, t_ns=T0 + (k * 3 + int(v[-1])) * 10 * MS)
    sub_session, _, pub_session = zenoh_pair
    changes = []
    lock = threading.Lock()

    def on(sample):
        with lock:
            changes.append((str(sample.key_expr).split("/")[2], sample.kind == zenoh.SampleKind.PUT))

    sub = sub_session.liveliness().declare_subscriber("mtusp/fleet/*/alive", on)
    try:
        routed(sub_session, pub_session)
        replay(path, pub_session, speed=1.0, liveliness=True)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            with lock:
                if len(changes) >= 8:
                    break
            time.sleep(0.02)
        time.sleep(0.2)
    finally:
        sub.undeclare()
    by_vehicle = {v: [put for w, put in changes if w == v] for v in fresh}
    assert by_vehicle == {"ugv1": [True, False], "ugv2": [True, False, True, False], "ugv3": [True, False]}
    assert changes.index(("ugv3", False)) < changes.index(("ugv1", False))  # ugv3 went first


def test_a_log_written_before_a_change_still_replays(zenoh_pair):
    """tests/data/runlog-v1.mcap (tests/data/make_runlog_v1.py): the wire format holds."""
    from pathlib import Path

    from mission_io.mcaplog import iter_records

    path = Path(__file__).parents[1] / "data" / "runlog-v1.mcap"
    sub_session, _, pub_session = zenoh_pair
    col = Collector(sub_session)
    try:
        routed(sub_session, pub_session)
        result = replay(path, pub_session, speed=math.inf, topics=["*"])
        got = col.wait_for(result.messages)
    finally:
        col.close()
    assert not result.stopped and len(got) == result.messages == 2 + 10 + 10 + 1  # events, statuses, frames, plan
    assert result.per_key["mtusp/fleet/ugv1/status"] == 5 and result.per_key["mtusp/fleet/ugv2/status"] == 5
    assert result.per_key["mtusp/events"] == 2
    (logged_plan,) = [r.decoded() for r in iter_records(path, ["/plan"])]
    (published,) = [json.loads(p) for k, p, _, _ in got if k == zenoh_key("/plan")]
    assert published == logged_plan
    frames = [unpack_mavlink(p) for k, p, _, _ in got if k == "mtusp/fleet/ugv2/mavlink"]
    assert len(frames) == 5 and frames[0][0] == "rx" and frames[0][2][:1] == b"\xfd"

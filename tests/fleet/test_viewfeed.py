"""fleet.viewfeed: a viewer subscribed on a real Zenoh session gets the plan in force and the roster from
the coordinator at once, then each status, event, plan and liveliness change raw as it comes; without a
coordinator the catch-up asks come back empty, no error."""

from __future__ import annotations

import threading
import time

import pytest

from fleet import keys
from fleet.viewfeed import fetch_plan, fetch_roster, subscribe
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session


class Sink:
    """A :class:`fleet.viewfeed.FleetSink` that keeps every call, in order."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []
        self._cond = threading.Condition()

    def _add(self, *call) -> None:
        with self._cond:
            self.calls.append(call)
            self._cond.notify_all()

    def on_status(self, payload: bytes) -> None:
        self._add("status", payload)

    def on_plan(self, payload: bytes) -> None:
        self._add("plan", payload)

    def on_event(self, payload: bytes) -> None:
        self._add("event", payload)

    def on_alive(self, vehicle: str, present: bool) -> None:
        self._add("alive", vehicle, present)

    def on_roster(self, payload: bytes) -> None:
        self._add("roster", payload)

    def wait_for(self, call: tuple, timeout_s: float = 5.0) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: call in self.calls, timeout_s)


@pytest.fixture
def sessions():
    endpoint = loopback_endpoint()
    coord = open_session(ZenohSettings(listen=(endpoint,)))
    viewer = open_session(ZenohSettings(connect=(endpoint,)))
    try:
        deadline = time.monotonic() + 10
        while not list(viewer.info.peers_zid()):
            assert time.monotonic() < deadline, "sessions did not connect"
            time.sleep(0.02)
        yield coord, viewer
    finally:
        viewer.close()
        coord.close()


def _answer(session, key: str, payload: bytes):
    def on_query(query):
        query.reply(key, payload)
        query.drop()
    return session.declare_queryable(key, on_query)


def test_a_late_viewer_catches_up_then_follows_the_fleet(sessions):
    coord, viewer = sessions
    qs = [_answer(coord, keys.PLAN, b'{"version": 3}'), _answer(coord, keys.ROSTER, b'{"lost": {}}')]
    token = coord.liveliness().declare_token(keys.alive("ugv1"))   # already up when the viewer joins
    time.sleep(0.3)   # the queryables reach the viewer's session
    sink = Sink()
    subs = subscribe(viewer, sink)
    try:
        # the catch-up is done when subscribe returns: the plan in force, then the roster
        assert [c for c in sink.calls if c[0] != "alive"] == [("plan", b'{"version": 3}'), ("roster", b'{"lost": {}}')]
        assert sink.wait_for(("alive", "ugv1", True)), sink.calls   # the liveliness history
        deadline = time.monotonic() + 10
        while not sink.wait_for(("status", b"s1"), 0.1):   # until the subscription has reached the coordinator
            assert time.monotonic() < deadline, "the status subscription never reached the publisher"
            coord.put(keys.status("ugv1"), b"s1")
        coord.put(keys.status("ugv2"), b"s2")
        coord.put(keys.EVENTS, b"e1")
        coord.put(keys.PLAN, b'{"version": 4}')
        coord.put("mtusp/fleet/ugv1/mission", b"not for viewers")
        assert sink.wait_for(("status", b"s2")) and sink.wait_for(("event", b"e1"))
        assert sink.wait_for(("plan", b'{"version": 4}'))
        token.undeclare()
        assert sink.wait_for(("alive", "ugv1", False)), sink.calls
        time.sleep(0.2)
        kinds = {c[0] for c in sink.calls}
        assert kinds == {"plan", "roster", "alive", "status", "event"}
        assert b"not for viewers" not in {c[1] for c in sink.calls}
        assert [c for c in sink.calls if c[0] == "plan"] == [("plan", b'{"version": 3}'), ("plan", b'{"version": 4}')]
    finally:
        for s in subs:
            s.undeclare()
        for q in qs:
            q.undeclare()


def test_without_a_coordinator_the_catch_up_is_empty_and_quiet(sessions):
    _, viewer = sessions
    sink = Sink()
    t0 = time.monotonic()
    fetch_plan(viewer, sink, timeout_s=0.3)
    fetch_roster(viewer, sink, timeout_s=0.3)
    assert sink.calls == [] and time.monotonic() - t0 < 5.0

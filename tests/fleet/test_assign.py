"""The assignment RPC against real Zenoh queryables standing in for the bridges."""

import time

import pytest

from fleet import keys
from fleet.assign import AssignFailure, AssignmentRpc
from fleet.events import AssignmentFailed, AssignmentHeld, AssignmentSent
from fleet.records import Assignment, AssignmentReply
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session


@pytest.fixture
def sessions():
    endpoint = loopback_endpoint()
    coord = open_session(ZenohSettings(listen=(endpoint,)))
    bridges = open_session(ZenohSettings(connect=(endpoint,)))
    try:
        deadline = time.monotonic() + 10
        while not list(bridges.info.peers_zid()):
            assert time.monotonic() < deadline, "sessions did not connect"
            time.sleep(0.02)
        yield coord, bridges
    finally:
        bridges.close()
        coord.close()


def _serve(session, vehicle, answer):
    def on_query(query):
        a = Assignment.from_json(query.payload.to_bytes())
        reply = answer(a)
        if reply is not None:
            query.reply(query.key_expr, reply.to_json())
        query.drop()
    return session.declare_queryable(keys.mission(vehicle), on_query)


def _assignment(v, version=1):
    return Assignment.of_route(v, version, [(0.5, 0.5), (2.5, 0.5)], reason="initial", sensor_range_m=3.0)


def test_one_round_holds_refuses_and_times_out_each_naming_why(sessions):
    coord, bridges = sessions
    qs = [_serve(bridges, "ok", lambda a: AssignmentReply("ok", a.plan_version, True, items=3, upload_ns=12_300_000)),
          _serve(bridges, "refuses", lambda a: AssignmentReply("refuses", a.plan_version, False, error="denied")),
          _serve(bridges, "stale", lambda a: AssignmentReply("stale", a.plan_version - 1, True))]
    try:
        time.sleep(0.3)
        events = []
        rpc = AssignmentRpc(coord, timeout_s=1.0, publish=events.append)
        failed = rpc.round([_assignment(v, 2) for v in ("ok", "refuses", "stale", "gone")], attempt=1)
    finally:
        for q in qs:
            q.undeclare()
    assert failed == [AssignFailure(vehicle="refuses", error="denied"),
                      AssignFailure(vehicle="stale", error="no reply (bridge gone?)"),
                      AssignFailure(vehicle="gone", error="no reply (bridge gone?)")]
    sent = [e for e in events if isinstance(e, AssignmentSent)]
    assert [(e.vehicle, e.version, e.waypoints, e.attempt) for e in sent] == [
        (v, 2, 2, 1) for v in ("ok", "refuses", "stale", "gone")]
    assert events[:4] == sent  # every query goes out before any reply is read
    (held,) = [e for e in events if isinstance(e, AssignmentHeld)]
    assert (held.vehicle, held.version, held.items, held.upload_ms) == ("ok", 2, 3, 12.3)
    assert [(e.vehicle, e.error) for e in events if isinstance(e, AssignmentFailed)] == [
        (f.vehicle, f.error) for f in failed]


def test_a_bad_timeout_is_refused():
    with pytest.raises(ValueError, match="timeout_s 0"):
        AssignmentRpc(None, timeout_s=0, publish=print)

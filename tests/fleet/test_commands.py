"""Commands for one rover (fleet.commands): each kind round-trips through its JSON and is told apart
by its action, bad payloads are refused naming what is wrong, and ``send_command`` asks over a real
Zenoh session and turns every answer (a reply, an error, garbage, silence) into a CommandReply."""

from __future__ import annotations

import json
import time
from contextlib import contextmanager

import pytest

from fleet import keys
from fleet.commands import (CommandReply, HoldAction, HoldCommand, HomeCommand, SkipCommand, command_from_json,
                            send_command)
from fleet.errors import RecordError
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session


@pytest.mark.parametrize("command", [
    SkipCommand(vehicle="ugv1", plan_version=3, to_waypoint=4),
    HoldCommand(vehicle="ugv1", action="hold", reason="ugv2 crosses ahead"),
    HoldCommand(vehicle="ugv1", action=HoldAction.RESUME),
    HomeCommand(vehicle="ugv1", reason="operator"),
], ids=["skip", "hold", "resume", "home"])
def test_every_command_comes_back_from_its_json_as_itself(command):
    assert command_from_json(command.to_json()) == command
    assert command_from_json(json.loads(command.to_json())) == command   # a decoded dict too


def test_a_hold_command_keeps_its_action_as_the_enum_and_writes_the_word():
    cmd = HoldCommand(vehicle="ugv1", action="resume")
    assert cmd.action is HoldAction.RESUME and json.loads(cmd.to_json())["action"] == "resume"


@pytest.mark.parametrize("make, message", [
    (lambda: SkipCommand(vehicle="ugv1", plan_version=1, to_waypoint=-1), "to_waypoint=-1 must be an integer >= 0"),
    (lambda: SkipCommand(vehicle="ugv1", plan_version=1, to_waypoint=1.5), "to_waypoint=1.5 must be an integer"),
    (lambda: SkipCommand(vehicle="ugv1", plan_version=1, to_waypoint=1, action="jump"), "'jump' is not understood"),
    (lambda: HoldCommand(vehicle="ugv1", action="park"), "'park' must be 'hold' or 'resume'"),
    (lambda: HomeCommand(vehicle="ugv1", action="rtl"), "'rtl' must be 'home'"),
])
def test_a_bad_command_is_refused_naming_the_value(make, message):
    with pytest.raises(RecordError, match=message):
        make()


@pytest.mark.parametrize("payload, message", [
    (b"not json", "command payload is not JSON"),
    (b'{"action": "skip", "vehicle": "ugv1", "plan_version": 1}', "SkipCommand payload lacks to_waypoint"),
    (b'{"action": "hold"}', "HoldCommand payload lacks vehicle"),
    (b'{"vehicle": "ugv1", "plan_version": 1, "to_waypoint": 2, "action": "dance"}', "'dance' is not understood"),
    (b"[1, 2]", "must be a JSON object"),
    (b'{"vehicle": "ugv1", "plan_version": 1, "to_waypoint": 2, "action": ["home"]}', "is not understood"),
])
def test_a_bad_payload_is_refused_naming_what_is_wrong(payload, message):
    with pytest.raises(RecordError, match=message):
        command_from_json(payload)


def test_a_reply_round_trips_and_a_bad_one_is_refused():
    reply = CommandReply(vehicle="ugv1", ok=True, seq=7, method="mode")
    assert CommandReply.from_json(reply.to_json()) == reply
    with pytest.raises(RecordError, match="CommandReply payload lacks ok"):
        CommandReply.from_json(b'{"vehicle": "ugv1"}')
    with pytest.raises(RecordError, match="CommandReply payload is not JSON"):
        CommandReply.from_json(b'{"vehicle": "ugv1", "ok": true,')
    assert CommandReply.from_json({"vehicle": "ugv1", "ok": False, "later": 1}).error == ""  # unknown keys: ignored


@contextmanager
def answering(answer):
    """A listening session with a queryable on ugv1's command key that answers each query with
    ``answer(query)`` (a stand-in for the bridge), and a session connected to it to ask from."""
    endpoint = loopback_endpoint()
    bridge_side = open_session(ZenohSettings(listen=(endpoint,)))
    asking = None
    try:
        queryable = bridge_side.declare_queryable(keys.command("ugv1"), answer)
        asking = open_session(ZenohSettings(connect=(endpoint,)))
        deadline = time.monotonic() + 10
        while not list(asking.info.peers_zid()):
            assert time.monotonic() < deadline, "zenoh sessions did not connect"
            time.sleep(0.02)
        yield asking
        queryable.undeclare()
    finally:
        if asking is not None:
            asking.close()
        bridge_side.close()


SKIP = SkipCommand(vehicle="ugv1", plan_version=2, to_waypoint=3)


def test_send_command_delivers_the_command_and_returns_the_bridges_reply():
    asked = []

    def answer(query):
        asked.append(command_from_json(query.payload.to_bytes()))
        query.reply(query.key_expr, CommandReply(vehicle="ugv1", ok=True, seq=5).to_json())

    with answering(answer) as session:
        reply = send_command(session, SKIP, timeout_s=5.0)
    assert asked == [SKIP]
    assert reply.ok and reply.seq == 5 and reply.vehicle == "ugv1"


@pytest.mark.parametrize("answer, error", [
    (lambda q: q.reply_err(b"mission item 9 does not exist"), "mission item 9 does not exist"),
    (lambda q: q.reply(q.key_expr, b"garbage"), "CommandReply payload is not JSON"),
    (lambda q: None, "no reply (bridge gone?)"),
], ids=["error", "garbage", "silence"])
def test_send_command_turns_a_refusal_garbage_or_silence_into_a_failed_reply(answer, error):
    with answering(answer) as session:
        reply = send_command(session, SKIP, timeout_s=1.0)
    assert not reply.ok and reply.vehicle == "ugv1" and error in reply.error, reply.error


def test_send_command_without_a_session_fails_at_once():
    reply = send_command(None, HomeCommand(vehicle="ugv4"), timeout_s=5.0)
    assert not reply.ok and reply.vehicle == "ugv4" and reply.error == "no Zenoh session"

"""``mtusp replay``: the command connects where it is told, publishes the chosen topics and says
when nobody heard. Replay itself (fleet.replay): tests/fleet/test_replay.py, whose recording and
Zenoh pair these tests share."""

from __future__ import annotations

import json
import math

from fleet.replay import replay, zenoh_key
from fleet.zconfig import loopback_endpoint
from mtusp.app import main
from tests.fleet.test_replay import VEHICLES, Collector, recorded, routed, zenoh_pair  # noqa: F401  (fixtures)


def test_cli_replay_connects_and_publishes_the_chosen_topics(recorded, zenoh_pair, capsys):
    path, sent = recorded
    sub_session, endpoint, _ = zenoh_pair
    col = Collector(sub_session)
    try:
        rc = main(["replay", str(path), "--speed", "inf", "--topics", "/fleet/ugv1/*", "/events",
                   "--zenoh-connect", endpoint, "--wait", "0.5"])
        expected = [s for s in sent if s[0] in ("/fleet/ugv1/status", "/events")]
        got = col.wait_for(len(expected))
    finally:
        col.close()
    assert rc == 0
    assert [(k, json.loads(p)) for k, p, _, _ in got] == [(zenoh_key(t), m) for t, m in expected]
    assert f"replayed {len(expected)} messages" in capsys.readouterr().out


def test_a_replay_nobody_hears_is_not_a_success(recorded, capsys):
    """Nothing listens at the endpoint: the replay goes nowhere and says so, exit 1."""
    path, _ = recorded
    rc = main(["replay", str(path), "--speed", "inf", "--zenoh-connect", loopback_endpoint(), "--wait", "0.3"])
    captured = capsys.readouterr()
    assert rc == 1 and "replayed" not in captured.out
    assert "nobody received" in captured.err and "no Zenoh peer or router was connected" in captured.err


def test_a_peer_without_subscribers_hears_nothing_and_a_partial_audience_is_named(recorded, zenoh_pair, capsys):
    path, _ = recorded
    sub_session, endpoint, pub_session = zenoh_pair
    rc = main(["replay", str(path), "--speed", "inf", "--zenoh-connect", endpoint, "--wait", "0.5"])
    captured = capsys.readouterr()
    assert rc == 1 and "nobody received" in captured.err and "connected to peer" in captured.err, captured.err
    col = Collector(sub_session, key="mtusp/fleet/*/status")
    try:
        routed(sub_session, pub_session)
        result = replay(path, pub_session, speed=math.inf)
    finally:
        col.close()
    assert result.heard_keys == {f"mtusp/fleet/{v}/status" for v in VEHICLES}
    assert result.unheard_keys == ["mtusp/events", "mtusp/plan"]

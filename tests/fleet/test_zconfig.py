"""Zenoh sessions as the fleet opens them: loopback peers, liveliness, short lease."""

import json
import signal
import subprocess
import sys
import threading
import time

import pytest

from fleet.errors import FleetError
from fleet.childenv import child_env
from fleet.zconfig import ZenohSettings, build_config, effective, loopback_endpoint, open_session, start_router

TOKEN_HOLDER = """
import sys, time
from fleet.zconfig import ZenohSettings, open_session
s = open_session(ZenohSettings(connect=(sys.argv[1],), lease_ms=int(sys.argv[2])))
tok = s.liveliness().declare_token("mtusp/fleet/t1/alive")
print("ready", flush=True)
while True:
    time.sleep(1)
"""


def _watch_deletes(session):
    import zenoh

    events = []
    cond = threading.Condition()

    def cb(sample):
        with cond:
            events.append((time.monotonic(), sample.kind == zenoh.SampleKind.PUT))
            cond.notify_all()

    sub = session.liveliness().declare_subscriber("mtusp/fleet/*/alive", cb, history=True)
    return sub, events, cond


def _wait(cond, pred, timeout):
    deadline = time.monotonic() + timeout
    with cond:
        while not pred():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            cond.wait(left)
    return True


@pytest.mark.parametrize("how, limit_s", [("kill", 0.9), ("stop", 5.0)])
def test_token_of_a_killed_or_hung_process_goes_within_limit(how, limit_s):
    endpoint = loopback_endpoint()
    coord = open_session(ZenohSettings(listen=(endpoint,), lease_ms=1000))
    proc = subprocess.Popen([sys.executable, "-c", TOKEN_HOLDER, endpoint, "1000"], env=child_env(),
                            stdout=subprocess.PIPE, text=True)
    try:
        sub, events, cond = _watch_deletes(coord)
        assert _wait(cond, lambda: any(put for _, put in events), 15.0), "token never appeared"
        t0 = time.monotonic()
        proc.send_signal(signal.SIGKILL if how == "kill" else signal.SIGSTOP)
        assert _wait(cond, lambda: any(not put for _, put in events), limit_s + 10.0)
        dt = next(t for t, put in events if not put) - t0
        assert dt < limit_s, f"{how}: DELETE after {dt:.3f} s"
        if how == "stop":
            assert dt > 0.3  # the lease, not a closed socket, noticed it
        sub.undeclare()
    finally:
        proc.send_signal(signal.SIGCONT)
        proc.kill()
        proc.wait(timeout=5)
        coord.close()


def test_config_carries_lease_endpoints_and_no_multicast():
    cfg = build_config(ZenohSettings(listen=("tcp/127.0.0.1:35001",), connect=("tcp/127.0.0.1:35002",),
                                     lease_ms=750))
    assert json.loads(cfg.get_json("transport/link/tx/lease")) == 750
    assert json.loads(cfg.get_json("scouting/multicast/enabled")) is False
    assert json.loads(cfg.get_json("listen/endpoints")) == ["tcp/127.0.0.1:35001"]
    assert json.loads(cfg.get_json("connect/endpoints")) == ["tcp/127.0.0.1:35002"]
    assert json.loads(cfg.get_json("mode")) == "peer"


def test_config_file_points_at_a_router_started_from_python(tmp_path):
    endpoint = loopback_endpoint()
    router = start_router(endpoint)
    try:
        conf = tmp_path / "fleet.json5"
        conf.write_text('{ mode: "client", connect: { endpoints: ["%s"] }, '
                        'scouting: { multicast: { enabled: false } } }' % endpoint)
        a = open_session(ZenohSettings(config_file=str(conf)))
        b = open_session(ZenohSettings(config_file=str(conf)))
        got = []
        done = threading.Event()
        sub = b.declare_subscriber("mtusp/plan", lambda s: (got.append(s.payload.to_bytes()), done.set()))
        deadline = time.monotonic() + 10
        while not done.is_set() and time.monotonic() < deadline:
            a.put("mtusp/plan", b"hello")  # two clients meet only through the router
            done.wait(0.1)
        assert got and got[0] == b"hello"
        sub.undeclare()
        a.close()
        b.close()
    finally:
        router.close()


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="lease_ms"):
        ZenohSettings(lease_ms=1)
    with pytest.raises(ValueError, match="mode"):
        ZenohSettings(mode="mesh")
    with pytest.raises(FleetError, match="does not exist"):
        build_config(ZenohSettings(config_file="/nonexistent/z.json5"))


# -- what overrides what (docs/deployment.md) --------------------------------------------------

def _get(cfg, key):
    return json.loads(cfg.get_json(key))


def test_without_a_file_our_defaults_apply():
    cfg = build_config(ZenohSettings())
    assert _get(cfg, "mode") == "peer" and _get(cfg, "listen/endpoints") == []
    assert _get(cfg, "transport/link/tx/lease") == 1000 and _get(cfg, "transport/link/tx/keep_alive") == 4
    assert _get(cfg, "connect/retry")["period_max_ms"] == 1000
    assert _get(cfg, "namespace") is None


def test_a_config_file_keeps_its_lease_keep_alive_mode_and_listen_unless_given(tmp_path):
    conf = tmp_path / "z.json5"
    conf.write_text('{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:7001"] }, '
                    'listen: { endpoints: ["tcp/127.0.0.1:7002"] }, '
                    'transport: { link: { tx: { lease: 3000, keep_alive: 6 } } } }')
    cfg = build_config(ZenohSettings(config_file=str(conf)))
    assert _get(cfg, "transport/link/tx/lease") == 3000 and _get(cfg, "transport/link/tx/keep_alive") == 6
    assert _get(cfg, "mode") == "client"
    assert _get(cfg, "listen/endpoints") == ["tcp/127.0.0.1:7002"]   # no listener of ours imposed
    assert _get(cfg, "connect/endpoints") == ["tcp/127.0.0.1:7001"]
    cfg = build_config(ZenohSettings(config_file=str(conf), lease_ms=700, mode="peer", namespace="site-a",
                                     connect=("tcp/127.0.0.1:7003",), listen=("tcp/127.0.0.1:7004",)))
    assert _get(cfg, "transport/link/tx/lease") == 700 and _get(cfg, "transport/link/tx/keep_alive") == 6
    assert _get(cfg, "mode") == "peer" and _get(cfg, "namespace") == "site-a"
    assert _get(cfg, "connect/endpoints") == ["tcp/127.0.0.1:7003"]
    assert _get(cfg, "listen/endpoints") == ["tcp/127.0.0.1:7004"]
    eff = effective(ZenohSettings(config_file=str(conf)))
    assert eff.mode == "client" and eff.upstream and eff.lease_ms == 3000
    assert not effective(ZenohSettings(listen=("tcp/127.0.0.1:7005",))).upstream  # the hub


def test_settings_reproduce_as_flags_only_what_was_given():
    import argparse

    from fleet.zconfig import add_zenoh_arguments, settings_from_args

    s = ZenohSettings(connect=("tcp/127.0.0.1:7447",), mode="client", namespace="site-b", config_file="f.json5")
    assert "--zenoh-lease-ms" not in s.to_args()
    p = argparse.ArgumentParser()
    add_zenoh_arguments(p)
    assert settings_from_args(p.parse_args(s.to_args())) == s
    with pytest.raises(ValueError, match="namespace"):
        ZenohSettings(namespace="a//b")
    with pytest.raises(ValueError, match="list of endpoints"):
        ZenohSettings(listen="tcp/127.0.0.1:1")


def test_a_second_coordinator_on_the_host_gets_another_port_when_37447_is_taken():
    import socket

    from fleet.zconfig import coordinator_endpoint

    holder = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        try:
            holder.bind(("127.0.0.1", 37447))
            holder.listen()
        except OSError:
            pass  # already taken by someone else: the same situation
        other = coordinator_endpoint()
        assert other.startswith("tcp/127.0.0.1:") and not other.endswith(":37447")
    finally:
        holder.close()


def test_the_coordinator_link_sees_its_router_go_and_come_back():
    from fleet.link import FleetLink

    endpoint = loopback_endpoint()
    router = start_router(endpoint)
    changes = []
    cond = threading.Condition()

    def on_link(up, now):
        with cond:
            changes.append(up)
            cond.notify_all()

    link = FleetLink(ZenohSettings(mode="client", connect=(endpoint,)), on_status=print, on_alive=print,
                     on_link=on_link)
    link.open()
    try:
        assert link.upstream and link.effective.listen == ()
        assert link.peers().routers and link.peers().routers[0].endswith("@" + endpoint)
        router.close()
        assert _wait(cond, lambda: changes[-1:] == [False], 10.0), changes
        router = start_router(endpoint)
        assert _wait(cond, lambda: changes[-1:] == [True], 15.0), changes
        assert changes == [False, True]
    finally:
        link.close()
        router.close()


def test_the_documented_example_configs_are_valid():
    from pathlib import Path

    from fleet.scenario import load_scenario

    examples = Path(__file__).resolve().parents[2] / "fleet" / "examples"
    files = sorted((examples / "zenoh").glob("*.json5"))
    assert len(files) == 3
    for f in files:
        eff = effective(ZenohSettings(config_file=str(f)))
        assert eff.mode in ("router", "client") and all(e.startswith("tls/") for e in eff.listen + eff.connect)
    sc = load_scenario(examples / "routed-client.toml")
    z = sc.zenoh_settings(default_listen=("tcp/127.0.0.1:37447",))
    assert z.mode == "client" and z.listen == () and z.namespace == "site-a" and z.connect


@pytest.mark.parametrize("endpoint, message", [
    ("bogus", "is not of the form"),
    ("tcp/127.0.0.1", "needs a port number"),
    ("tcp/127.0.0.1:99999", "needs a port number"),
    ("http/127.0.0.1:80", "unknown protocol 'http'"),
])
def test_a_malformed_endpoint_is_named_before_zenoh_sees_it(endpoint, message):
    with pytest.raises(ValueError, match=message) as err:
        ZenohSettings(connect=(endpoint,))
    assert repr(endpoint) in str(err.value)


def test_well_formed_endpoints_pass_the_check():
    s = ZenohSettings(listen=("tcp/[::1]:7447", "udp/127.0.0.1:0#iface=lo"), connect=("unixsock-stream/tmp/z.sock",))
    assert s.listen[0] == "tcp/[::1]:7447"

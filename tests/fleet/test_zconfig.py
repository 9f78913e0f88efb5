"""Zenoh sessions as the fleet opens them: loopback peers, liveliness, short lease."""

import json
import signal
import subprocess
import sys
import threading
import time

import pytest

from fleet.errors import FleetError
from mtusp.app.procs import child_env
from fleet.zconfig import ZenohSettings, build_config, loopback_endpoint, open_session, start_router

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


@pytest.mark.parametrize("how, limit_s", [("kill", 0.5), ("stop", 2.5)])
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
        assert _wait(cond, lambda: any(not put for _, put in events), limit_s + 2.0)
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

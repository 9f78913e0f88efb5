"""fleet.web.server: the live page's HTTP and Server-Sent Events, over loopback, during a real run of
mock rovers (their bridges, Zenoh, the coordinator): the page fetched, two viewers' streams decoded
and rebuilt into the state the server holds, a fleet command answered by the coordinator."""

from __future__ import annotations

import base64
import http.client
import json
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

from fleet.livestate import LiveState
from fleet.web.server import LiveWebServer, parse_address
from tests.app.test_fleet_loop import area, fleet_run  # noqa: F401  (the fixture)


class Viewer:
    """One SSE client on its own thread: every event decoded, the state rebuilt from them."""

    def __init__(self, server: LiveWebServer) -> None:
        self.conn = http.client.HTTPConnection(server.host, server.port, timeout=30)
        self.conn.request("GET", "/stream")
        self.response = self.conn.getresponse()
        self.events: list[tuple[float, str, dict]] = []
        self.finished = threading.Event()
        self.snapshot = threading.Event()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        kind, data = "", b""
        try:
            for line in self.response:
                line = line.rstrip(b"\r\n")
                if line.startswith(b"event: "):
                    kind = line[7:].decode()
                elif line.startswith(b"data: "):
                    data += line[6:]
                elif not line and data:
                    msg = json.loads(data)
                    self.events.append((time.monotonic(), kind, msg))
                    self.snapshot.set()
                    kind, data = "", b""
                    if msg.get("outcome"):
                        self.finished.set()
        except (OSError, ValueError):
            pass

    def caught_up(self, seq: int, timeout_s: float) -> bool:
        """Whether the viewer got the event of ``seq`` within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if max((m["seq"] for _, k, m in self.events if k != "replay"), default=-1) >= seq:
                return True
            time.sleep(0.05)
        return False

    def rebuilt(self) -> dict:
        """The state as a page makes it: the last snapshot, then every delta after it."""
        last = max(i for i, (_, kind, _) in enumerate(self.events) if kind == "snapshot")
        snap = self.events[last][2]
        seen = np.frombuffer(base64.b64decode(snap["seen"]), dtype=np.uint8).copy()
        rovers = {r["vehicle"]: r for r in snap["rovers"]}
        tracks = {v: list(p) for v, p in snap["tracks"].items()}
        for _, _, d in (e for e in self.events[last + 1:] if e[1] == "delta"):
            cells = np.asarray(d["seen"], dtype=int).reshape(-1, 2)
            seen[cells[:, 0]] = cells[:, 1] + 1
            rovers.update({r["vehicle"]: r for r in d["rovers"]})
            for v, t in d["tracks"].items():
                tracks[v] = tracks.get(v, [])[:t["from"]] + t["points"]
        return {"seen": seen, "rovers": rovers, "tracks": tracks, "seq": self.events[-1][2]["seq"]}

    def close(self) -> None:
        self.conn.close()


def _post(server: LiveWebServer, body: bytes) -> tuple[int, dict]:
    req = urllib.request.Request(f"{server.url}command", data=body, method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=20) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_parse_address():
    assert parse_address("8765") == ("127.0.0.1", 8765)
    assert parse_address("0.0.0.0:80") == ("0.0.0.0", 80)
    assert parse_address("[::1]:9000") == ("::1", 9000)
    for bad in ("web", "host:", "70000"):
        with pytest.raises(ValueError, match="--web"):
            parse_address(bad)


def test_two_viewers_follow_a_real_run_and_a_command_reaches_the_coordinator(area, tmp_path):  # noqa: F811
    from fleet.operator import send_operator_command
    from fleet.viewfeed import subscribe
    from fleet.zconfig import ZenohSettings, open_session

    with fleet_run(area, tmp_path, count=2) as run:
        live = LiveState(area)
        session = open_session(ZenohSettings(connect=run.survey.zenoh.listen))
        subs = subscribe(session, live)
        server = LiveWebServer(live, port=0, hz=5.0,
                               command=lambda cmd: send_operator_command(session, cmd, timeout_s=10.0)).start()
        with urllib.request.urlopen(server.url, timeout=10) as r:
            page = r.read().decode()
        with urllib.request.urlopen(f"{server.url}app.js", timeout=10) as r:
            script = r.read().decode()
        first = Viewer(server)
        got = {}

        def mid_run():
            second = got["second"] = Viewer(server)
            assert second.snapshot.wait(10.0)
            got["viewers"] = server.viewers
            got["unknown"] = _post(server, json.dumps({"action": "pause", "vehicles": ["ugv9"]}).encode())
            got["bad"] = _post(server, b'{"action": "fly"}')
            return second
        run.when_reached("ugv1", 0.3, mid_run)
        t0 = time.monotonic()
        result = run.survey.run()
        elapsed = time.monotonic() - t0
        assert first.finished.wait(10.0) and got["second"].finished.wait(10.0), "no delta with the outcome"
        for s in subs:          # the feed stops (the bridges still publish): the state stands still
            s.undeclare()
        live.tick()
        final = live.snapshot().seq
        for v in (first, got["second"]):
            assert v.caught_up(final, 10.0), f"a viewer stopped at seq {v.events[-1][2]['seq']} of {final}"
        with urllib.request.urlopen(f"{server.url}state", timeout=10) as r:
            state = json.loads(r.read())
        server.close()
        for v in (first, got["second"]):
            v.close()
        session.close()
    assert result.outcome == "complete", result.message
    assert "<canvas" in page and 'src="app.js"' in page and "EventSource" in script and "http" not in script
    assert got["viewers"] == 2
    assert got["unknown"][0] == 200 and not got["unknown"][1]["ok"]
    assert got["unknown"][1]["message"] == "unknown vehicle ugv9 (the run has ugv1, ugv2)", got["unknown"]
    assert got["bad"][0] == 400 and "fly" in got["bad"][1]["message"]
    assert state["outcome"] == "complete" and set(state["vehicles"]) == {"ugv1", "ugv2"}
    truth = np.frombuffer(base64.b64decode(state["seen"]), dtype=np.uint8)
    assert (truth > 0).sum() >= 0.9 * area.free.sum() and set(np.unique(truth)) == {0, 1, 2}
    for viewer in (first, got["second"]):
        kinds = [k for _, k, _ in viewer.events]
        assert kinds[0] == "snapshot" and kinds.count("snapshot") == 1 and len(kinds) > 10
        rebuilt = viewer.rebuilt()
        assert (rebuilt["seen"] == truth).all()
        assert rebuilt["rovers"] == {r["vehicle"]: r for r in state["rovers"]}
        assert rebuilt["tracks"] == state["tracks"]
        seqs = [m["seq"] for _, k, m in viewer.events if k != "replay"]
        assert seqs == sorted(set(seqs)), "a delta twice or out of order"
    times = [t for t, k, _ in first.events if k == "delta"]
    assert len(times) <= 5.0 * elapsed + 5, (len(times), elapsed)   # at 5 Hz at the most
    assert {r["state"] for r in state["rovers"]} <= {"done", "driving"}   # the run ends when all is seen

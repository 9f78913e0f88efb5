""":class:`fleet.bridgeproc.BridgeProcess`: a real bridge process for a mock rover over loopback
(MAVLink over UDP, Zenoh over TCP). Its liveliness token comes and goes with the process:
SIGKILL drops it at once, SIGSTOP when the lease runs out and SIGCONT brings it back; close
ends it with SIGTERM; its output goes to the log file given."""

from __future__ import annotations

import signal
import threading

import pytest

from fleet import keys
from fleet.bridge import BridgeConfig
from fleet.bridgeproc import BridgeProcess
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from mission_io.geodesy import GeoFrame

FRAME = GeoFrame(47.397742, 8.545594, 488.0)


class Tokens:
    """The liveliness token of one vehicle as a subscriber sees it: True when put, False when deleted."""

    def __init__(self, session, vehicle: str) -> None:
        import zenoh

        self.seen: list[bool] = []
        self.cond = threading.Condition()

        def on_alive(sample) -> None:
            with self.cond:
                self.seen.append(sample.kind == zenoh.SampleKind.PUT)
                self.cond.notify_all()
        self.sub = session.liveliness().declare_subscriber(keys.alive(vehicle), on_alive, history=True)

    def wait(self, count: int, timeout_s: float = 20.0) -> list[bool]:
        """The first ``count`` changes, once there are that many (an error after ``timeout_s``)."""
        with self.cond:
            assert self.cond.wait_for(lambda: len(self.seen) >= count, timeout_s), f"token changes: {self.seen}"
            return self.seen[:count]


@pytest.fixture
def rig(tmp_path):
    from fleet.mock import MockFleet, RoverSpec

    lat, lon, alt = FRAME.to_wgs84(2.0, 2.0)
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    tokens = Tokens(session, "ugv3")
    try:
        with MockFleet.spawn([RoverSpec(sysid=3, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt)]) as fleet:
            rover = fleet.rovers[0]
            cfg = BridgeConfig("ugv3", rover.url, 3, FRAME.lat_deg, FRAME.lon_deg, FRAME.alt_m,
                               zenoh=ZenohSettings(connect=(endpoint,), lease_ms=1000))
            yield cfg, tokens, tmp_path / "bridge-ugv3.log"
    finally:
        tokens.sub.undeclare()
        session.close()


def test_a_killed_bridge_takes_its_token_with_it(rig):
    cfg, tokens, log_path = rig
    bridge = BridgeProcess.spawn(cfg, log_path, verbose=True)
    try:
        assert tokens.wait(1) == [True] and bridge.alive()
        bridge.kill()
        assert tokens.wait(2) == [True, False]
        assert bridge.popen.wait(timeout=10) == -signal.SIGKILL and not bridge.alive()
    finally:
        bridge.close()
    assert bridge.log_path == log_path and "ugv3" in log_path.read_text()   # -v: the bridge's own log lines


def test_a_hung_bridge_loses_its_token_with_the_lease_and_regains_it_when_resumed(rig):
    cfg, tokens, log_path = rig
    bridge = BridgeProcess.spawn(cfg, log_path)
    try:
        assert tokens.wait(1) == [True]
        bridge.hang()
        assert tokens.wait(2) == [True, False] and bridge.alive()   # stopped, not dead
        bridge.resume()
        assert tokens.wait(3) == [True, False, True]
    finally:
        bridge.close()
    assert bridge.popen.returncode == 0                            # SIGTERM: the bridge stops cleanly
    bridge.close()                                                 # closing again is harmless


def test_closing_a_stopped_bridge_ends_it(rig):
    cfg, tokens, _ = rig
    bridge = BridgeProcess.spawn(cfg)                              # no log file: output discarded
    assert tokens.wait(1) == [True]
    bridge.hang()
    bridge.close(timeout_s=10.0)
    assert not bridge.alive() and bridge.log_path is None and tokens.wait(2) == [True, False]

"""Parameters by name over MAVLink: read, set with read-back, errors naming parameter and vehicle.

Against the loopback mock rover (ArduPilot 4.7 names and types) and, for PX4's bytewise
integer encoding, a small scripted PX4 parameter peer over UDP loopback (the mock's PX4
flavour has no integer parameter that can be set). The same calls against ArduPilot SITL:
tests/sitl/test_params_sitl.py.
"""

from __future__ import annotations

import os
import struct
import threading

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.errors import MissionInputError, MissionIOError  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.params import (ParamNotFoundError, ParamRejectedError, ParamTimeoutError,  # noqa: E402
                               VehicleParams, same_value)

HOME = dict(home_lat_deg=47.0, home_lon_deg=8.0)
FAST = dict(timeout_s=0.2, retries=2)


@pytest.fixture(scope="module")
def mock():
    with MockFleet.spawn([RoverSpec(sysid=3, acceptance_radius_m=1.0, **HOME)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(3, timeout=5.0)
            yield fleet.rovers[0], link


def test_read_by_name_reports_value_type_and_by_name_index(mock):
    _, link = mock
    p = VehicleParams(link, 3, vehicle="ugv3", **FAST)
    v = p.read("WP_RADIUS")
    assert v.name == "WP_RADIUS" and v.type_name == "REAL32"
    assert v.value == pytest.approx(1.0)
    sysid = p.read("MAV_SYSID")
    assert sysid.value == 3.0 and sysid.type_name == "INT16" and sysid.is_integer


def test_read_many_at_once_and_missing_ok(mock):
    _, link = mock
    p = VehicleParams(link, 3, vehicle="ugv3", **FAST)
    got = p.read_many(["WP_SPEED", "WP_RADIUS", "NO_SUCH_PARAM", "SERVO1_FUNCTION"], missing_ok=True)
    assert set(got) == {"WP_SPEED", "WP_RADIUS", "SERVO1_FUNCTION"}
    with pytest.raises(ParamNotFoundError) as err:
        p.read_many(["WP_SPEED", "NO_SUCH_PARAM"])
    assert err.value.name == "NO_SUCH_PARAM"


def test_unknown_name_is_no_such_parameter_after_retries(mock):
    _, link = mock
    p = VehicleParams(link, 3, vehicle="ugv3", **FAST)
    with pytest.raises(ParamNotFoundError) as err:
        p.read("NO_SUCH_PARAM")
    text = str(err.value)
    assert "ugv3 (system 3)" in text and "NO_SUCH_PARAM" in text and "no such parameter" in text
    assert "3 requests" in text
    assert isinstance(err.value, MissionIOError) and isinstance(err.value, LookupError)


def test_set_float_reads_back_within_float32(mock):
    _, link = mock
    p = VehicleParams(link, 3, vehicle="ugv3", **FAST)
    echo = p.set("WP_RADIUS", 0.35)
    assert echo.value != 0.35 and same_value(echo.value, 0.35, echo.param_type)  # float32 0.3499999940...
    assert same_value(VehicleParams(link, 3, **FAST).get("WP_RADIUS"), 0.35, echo.param_type)
    p.set("WP_RADIUS", 1.0)


def test_set_integer_uses_the_reported_type(mock):
    _, link = mock
    p = VehicleParams(link, 3, vehicle="ugv3", **FAST)
    before = p.read("WP_PIVOT_ANGLE")
    assert before.type_name == "INT16"
    echo = p.set("WP_PIVOT_ANGLE", 30)
    assert echo.value == 30.0 and echo.param_type == before.param_type
    with pytest.raises(MissionInputError, match="WP_PIVOT_ANGLE is INT16; 30.5 is not a whole number"):
        p.set("WP_PIVOT_ANGLE", 30.5)
    with pytest.raises(MissionInputError, match="out of its range"):
        p.set("WP_PIVOT_ANGLE", 40000)
    p.set("WP_PIVOT_ANGLE", before.value)


def test_set_refused_names_what_the_vehicle_keeps(mock):
    _, link = mock
    p = VehicleParams(link, 3, vehicle="ugv3", **FAST)
    with pytest.raises(ParamRejectedError) as err:
        p.set("MAV_SYSID", 9)  # read-only on the mock
    assert err.value.got == 3.0 and err.value.wanted == 9.0
    assert "ugv3 (system 3): parameter MAV_SYSID: set to 9 but the vehicle keeps 3" == str(err.value)
    with pytest.raises(ParamRejectedError, match="WP_RADIUS: set to -1 but the vehicle keeps 1"):
        p.set("WP_RADIUS", -1.0)


def test_set_unknown_name_is_not_found(mock):
    _, link = mock
    with pytest.raises(ParamNotFoundError, match="NO_SUCH_PARAM"):
        VehicleParams(link, 3, vehicle="ugv3", **FAST).set("NO_SUCH_PARAM", 1.0)


def test_bad_names_and_values_refused_before_sending(mock):
    _, link = mock
    p = VehicleParams(link, 3, **FAST)
    with pytest.raises(MissionInputError, match="1-16 ASCII"):
        p.read("A_NAME_LONGER_THAN_16")
    with pytest.raises(MissionInputError, match="not a finite number"):
        p.set("WP_RADIUS", float("nan"))
    with pytest.raises(MissionInputError, match="timeout_s"):
        VehicleParams(link, 3, timeout_s=0)


def test_silent_vehicle_is_a_timeout_not_a_missing_parameter():
    with MockFleet.spawn([RoverSpec(sysid=4, **HOME)]) as fleet:
        rover = fleet.rovers[0]
        with MavLink(rover.url) as link:
            link.wait_heartbeat(4, timeout=5.0)
            rover.hang()
            try:
                with pytest.raises(ParamTimeoutError) as err:
                    VehicleParams(link, 4, vehicle="ugv4", **FAST).read("WP_SPEED")
                assert "ugv4 (system 4): parameter WP_SPEED: no answer and no heartbeat" in str(err.value)
                assert isinstance(err.value, TimeoutError)
            finally:
                rover.resume()


# -- PX4: integers travel bytewise ------------------------------------------------------------

class Px4ParamPeer:
    """A PX4-like parameter server: heartbeat as PX4, CA_AIRFRAME (INT32, bytewise) and
    NAV_ACC_RAD (REAL32); answers reads and sets by name, unknown names not at all."""

    def __init__(self, port: int) -> None:
        from pymavlink import mavutil

        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1,
                                               dialect="ardupilotmega")
        self.values = {"CA_AIRFRAME": (6, 6), "NAV_ACC_RAD": (2.0, 9)}
        self.raw_sets: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _encode(self, name: str) -> float:
        value, kind = self.values[name]
        if kind == 6:
            return struct.unpack("<f", struct.pack("<i", int(value)))[0]
        return float(value)

    def _send(self, name: str) -> None:
        self.conn.mav.param_value_send(name.encode(), self._encode(name), self.values[name][1], len(self.values), 0)

    def _run(self) -> None:
        import time

        next_hb = 0.0
        while not self._stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if time.monotonic() >= next_hb:
                try:
                    self.conn.mav.heartbeat_send(10, 12, 0, 0, 3)  # ground rover, PX4
                except OSError:
                    pass  # no client address yet
                next_hb = time.monotonic() + 0.2
            if msg is None:
                continue
            kind = msg.get_type()
            name = msg.param_id if kind in ("PARAM_REQUEST_READ", "PARAM_SET") else None
            if name not in self.values:
                continue
            if kind == "PARAM_SET":
                self.raw_sets.append(msg.param_value)
                ptype = self.values[name][1]
                if ptype == 6:
                    value = struct.unpack("<i", struct.pack("<f", msg.param_value))[0]
                else:
                    value = msg.param_value
                self.values[name] = (value, ptype)
            self._send(name)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.conn.close()


def test_px4_integer_parameters_are_bytewise(udp_port):
    port = udp_port()
    peer = Px4ParamPeer(port)
    try:
        with MavLink(f"udpout:127.0.0.1:{port}") as link:
            link.wait_heartbeat(1, timeout=5.0)
            p = VehicleParams(link, 1, vehicle="px4rover", **FAST)
            assert p.flavour == "px4" and p.encoding == "bytewise"
            airframe = p.read("CA_AIRFRAME")
            assert airframe.value == 6.0 and airframe.type_name == "INT32"
            assert p.set("CA_AIRFRAME", 5).value == 5.0
            assert peer.values["CA_AIRFRAME"] == (5, 6)
            assert struct.pack("<f", peer.raw_sets[-1]) == struct.pack("<i", 5)  # the int's bytes, not 5.0
            assert p.set("NAV_ACC_RAD", 0.5).value == 0.5
            cast = VehicleParams(link, 1, encoding="cast", **FAST)
            assert cast.read("CA_AIRFRAME").value != 5.0  # decoded as a value it is a denormal float
    finally:
        peer.close()

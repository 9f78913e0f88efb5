"""mission_io.position: the rover's reported fix (both flavours, from the mock rover) and the start tolerance."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.errors import MissionInputError  # noqa: E402
from mission_io.flavour import Flavour  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.position import Fix, StartRefusedError, gps_error_m, read_fix, start_tolerance_m  # noqa: E402


@pytest.mark.parametrize("flavour", list(Flavour))
def test_the_fix_is_where_the_rover_stands_and_ekf_only_where_reported(flavour):
    with MockFleet.spawn([RoverSpec(sysid=1, flavour=flavour.value, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            fix = read_fix(link, 1, flavour=flavour, timeout_s=5.0, vehicle="ugv1")
    assert fix.lat_deg == pytest.approx(47.0, abs=1e-5) and fix.lon_deg == pytest.approx(8.0, abs=1e-5)
    assert fix.valid and fix.why_invalid() == ""
    assert (fix.ekf_ok is None) == (flavour is Flavour.PX4)  # PX4 sends no EKF_STATUS_REPORT


def test_a_silent_rover_is_refused_naming_it():
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            fleet.rovers[0].hang()
            try:
                with pytest.raises(StartRefusedError, match="ugv1: no position reported within 0.5 s"):
                    read_fix(link, 1, flavour="ardupilot", timeout_s=0.5, vehicle="ugv1")
            finally:
                fleet.rovers[0].resume()


def test_the_tolerance_is_two_radii_or_the_gps_error():
    fix = Fix(47.0, 8.0, 3, hdop=1.0, h_acc_m=None, ekf_ok=True)
    assert gps_error_m(fix) == pytest.approx(2.5) and start_tolerance_m(0.5, fix) == pytest.approx(2.5)
    precise = Fix(47.0, 8.0, 6, hdop=1.0, h_acc_m=0.01, ekf_ok=None)
    assert gps_error_m(precise) == pytest.approx(0.02) and start_tolerance_m(0.25, precise) == 0.5
    assert start_tolerance_m(0.25, precise, override_m=3.0) == 3.0
    with pytest.raises(MissionInputError, match="must be a finite number > 0"):
        start_tolerance_m(0.25, precise, override_m=0.0)
    assert not Fix(47.0, 8.0, 3, None, None, ekf_ok=False).valid and "EKF" in Fix(47.0, 8.0, 3, None, None, False).why_invalid()

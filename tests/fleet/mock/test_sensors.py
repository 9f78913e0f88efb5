"""GPS and battery messages as Rover 4.7 SITL fills them (the values measured on SITL)."""

from __future__ import annotations

import pytest

from fleet.mock import MockFleet, RoverSpec

HOME = dict(home_lat_deg=47.3977, home_lon_deg=8.5456, home_alt_m=488.25)


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_gps_raw_int_sys_status_and_battery_status_as_sitl_sends_them(gcs, flavour):
    with MockFleet.spawn([RoverSpec(sysid=1, flavour=flavour, **HOME)]) as fleet:
        g = gcs(fleet.rovers[0].url)
        gps = g.recv("GPS_RAW_INT", 3, sysid=1)
        assert gps.fix_type == (6 if flavour == "ardupilot" else 3)
        assert (gps.satellites_visible, gps.eph, gps.epv, gps.h_acc, gps.v_acc) == (10, 121, 200, 300, 300)
        assert gps.alt_ellipsoid == gps.alt
        status = g.recv("SYS_STATUS", 3, sysid=1)
        assert status.voltage_battery == 12600 and status.battery_remaining == 100
        assert status.current_battery == 0                                   # standing still
        battery = g.recv("BATTERY_STATUS", 4, sysid=1)                       # ArduPilot: EXTRA3, 1 Hz
        assert battery is not None, "no BATTERY_STATUS"
        assert battery.id == 0 and battery.voltages[0] == 12600 and set(battery.voltages[1:]) == {65535}
        assert (battery.temperature, battery.battery_remaining, battery.charge_state) == (32767, 100, 1)


def test_battery_status_follows_the_extra3_stream(gcs):
    """REQUEST_DATA_STREAM EXTRA3 at 4 Hz quickens BATTERY_STATUS (and EKF_STATUS_REPORT) on SITL;
    EXTENDED_STATUS leaves it at 1 Hz."""
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME)]) as fleet:
        g = gcs(fleet.rovers[0].url)
        g.mav.request_data_stream_send(1, 1, 12, 4, 1)
        g.recv("BATTERY_STATUS", 3, sysid=1)
        got = g.collect(["BATTERY_STATUS", "SYS_STATUS"], 2.0, sysid=1)
        kinds = [m.get_type() for m in got]
        assert kinds.count("BATTERY_STATUS") >= 6 and kinds.count("SYS_STATUS") <= 3, kinds

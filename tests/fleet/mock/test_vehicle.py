"""The rover as a whole: booting, a stuck or slow rover, a battery that runs out."""

from __future__ import annotations

import math
import time

import pytest

from fleet.mock import MockFleet, RoverSpec


LAT, LON, ALT = 47.3977, 8.5456, 488.25
HOME = dict(home_lat_deg=LAT, home_lon_deg=LON, home_alt_m=ALT)
FLAT_HOME = dict(home_lat_deg=LAT, home_lon_deg=LON)


def test_boot_initialising_then_manual_and_nothing_flies_before_the_ekf_is_ready(gcs):
    """Rover 4.7 SITL: INITIALISING (CALIBRATING) at boot, then MANUAL; until GPS and EKF have a
    position, MISSION_COUNT is answered NO_SPACE, AUTO and arming are refused, prearm is unhealthy."""
    with MockFleet.spawn([RoverSpec(sysid=1, ekf_ready_s=10.0, **HOME)]) as fleet:
        started = time.monotonic()
        g = gcs(fleet.rovers[0].url)
        g.mav.request_data_stream_send(1, 1, 0, 10, 1)                      # every stream at 10 Hz
        hb = g.recv("HEARTBEAT", 2, sysid=1)
        assert (hb.custom_mode, hb.base_mode, hb.system_status) == (16, 65, 2)
        assert g.recv("HEARTBEAT", 5, cond=lambda m: m.custom_mode == 0, sysid=1).system_status == 4
        status = g.recv("SYS_STATUS", 2, sysid=1)
        assert status.onboard_control_sensors_present & 0x10000000
        assert not status.onboard_control_sensors_health & 0x10000000     # prearm failing
        ekf = g.recv("EKF_STATUS_REPORT", 2, sysid=1)
        assert ekf.flags & (16 | 512) == 0                                 # no absolute position
        assert g.recv("GPS_RAW_INT", 2, sysid=1).fix_type < 3
        g.mav.mission_count_send(1, 1, 3, 0)
        assert g.recv("MISSION_ACK", 2, sysid=1).type == 4                  # MAV_MISSION_NO_SPACE
        assert g.command(1, 400, 1).result == 4                            # arm: FAILED
        assert g.command(1, 176, 1, 15).result == 4                        # GUIDED needs a position
        assert time.monotonic() - started < 9.5, "the checks above ran after the rover became ready"
        ekf = g.recv("EKF_STATUS_REPORT", 15, cond=lambda m: m.flags & 528 == 528, sysid=1)
        assert ekf is not None and time.monotonic() - started > 9.5
        assert g.recv("SYS_STATUS", 2, cond=lambda m: m.onboard_control_sensors_health & 0x10000000,
                      sysid=1) is not None
        assert g.recv("GPS_RAW_INT", 2, sysid=1).fix_type == 6
        items = [g.item(1, i, LAT + i * 1e-4, LON, current=int(i == 0)) for i in range(3)]
        assert g.upload(1, items)[0] == 0
        assert g.command(1, 176, 1, 15).result == 0


def test_stuck_rover_heartbeats_but_makes_no_progress(gcs):
    spec = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=10.0, stuck_at_s=0.0)
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        g.fast_streams()
        g.start_mission(LAT, LON, [(20.0, 0.0)])
        assert g.recv("STATUSTEXT", 2, cond=lambda m: m.text == "Mission: 1 WP", sysid=1) is not None
        beats = g.collect("HEARTBEAT", 2.2, sysid=1)
        assert len(beats) >= 2
        assert all(hb.custom_mode == 10 and hb.base_mode & 128 for hb in beats)   # AUTO, armed
        positions = g.collect("LOCAL_POSITION_NED", 0.5, sysid=1)
        assert positions and max(math.hypot(p.x, p.y) for p in positions) < 0.01
        current = g.recv("MISSION_CURRENT", 3, sysid=1)
        assert current.seq == 1 and current.mission_state == 3                   # still ACTIVE
        assert g.recv("MISSION_ITEM_REACHED", 0.5, sysid=1) is None
    moving = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=10.0, stuck_at_s=1.5)
    with MockFleet.spawn([moving]) as fleet:       # the same mission moves until the fault starts
        g = gcs(fleet.rovers[0].url)
        g.fast_streams()
        g.start_mission(LAT, LON, [(200.0, 0.0)])
        moved = g.recv("LOCAL_POSITION_NED", 3, cond=lambda m: m.x > 1.0, sysid=1)
        assert moved is not None
        time.sleep(1.6)
        g.drain()
        a = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        time.sleep(0.5)
        g.drain()
        b = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        assert a.x > 1.0 and b.x == a.x and g.recv("HEARTBEAT", 2, sysid=1) is not None


def test_a_slow_rover_drives_its_mission_at_the_fraction_of_its_speed(gcs):
    import pytest

    from fleet.mock.errors import MockSpecError

    with pytest.raises(MockSpecError, match="speed_factor"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, speed_factor=0.0)
    cruise = {}
    for factor in (1.0, 0.5):
        spec = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=10.0, speed_m_s=2.0,
                         speed_factor=factor)
        with MockFleet.spawn([spec]) as fleet:
            g = gcs(fleet.rovers[0].url)
            g.fast_streams()
            g.start_mission(LAT, LON, [(200.0, 0.0)])
            assert g.recv("LOCAL_POSITION_NED", 5, cond=lambda m: m.x > 20.0, sysid=1) is not None   # cruising
            cruise[factor] = max(math.hypot(p.vx, p.vy) for p in g.collect("LOCAL_POSITION_NED", 0.5, sysid=1))
    assert cruise[1.0] == pytest.approx(2.0, abs=0.1) and cruise[0.5] == pytest.approx(1.0, abs=0.1), cruise


def test_battery_drains_while_driving_and_runs_out(gcs):
    spec = RoverSpec(sysid=1, battery_s=20.0, time_scale=20.0, speed_m_s=2.0, **FLAT_HOME)
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        far = [g.item(1, 0, LAT, LON, current=1), g.item(1, 1, LAT + 0.01, LON)]   # 1.1 km: beyond the battery
        assert g.upload(1, far)[0] == 0
        full = g.recv("SYS_STATUS", 2, sysid=1)
        assert full.battery_remaining == 100
        assert g.command(1, 400, 1).result == 0
        assert g.command(1, 300).result == 0
        text = g.recv("STATUSTEXT", 4, cond=lambda m: "Battery" in m.text, sysid=1)
        assert text is not None and text.severity <= 2
        empty = g.recv("SYS_STATUS", 2, sysid=1)
        assert empty.battery_remaining == 0 and empty.voltage_battery < full.voltage_battery
        hb = g.recv("HEARTBEAT", 2, sysid=1)
        assert hb.system_status == 5 and not hb.base_mode & 128       # CRITICAL, disarmed
        p1 = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        assert 30 < p1.x < 50                                           # 20 s at 2 m/s, then stopped
        assert g.command(1, 400, 1).result == 4                          # cannot arm again
        time.sleep(0.5)
        g.drain()
        assert g.recv("LOCAL_POSITION_NED", 2, sysid=1).x == pytest.approx(p1.x, abs=1e-3)


def test_prearm_and_mode_checks_answer_with_rovers_texts(bench):
    from fleet.mock import modes as md

    b = bench(ekf_ready_s=5.0)
    ack = b.command(400, 1)                                          # arm before the EKF is ready
    assert ack.result == 4 and [m.text for m in ack.after] == ["PreArm: AHRS: waiting for home"]
    assert b.command(400, 1, 21196).result == 0 and b.rover.armed     # forced
    ready = bench()
    assert not ready.rover.set_mode(md.AUTO)                          # no mission
    ready.rover.flush_texts()
    assert [m.text for m in ready.sent() if m.get_type() == "STATUSTEXT"] == ["No Mission. Can't set AUTO.",
                                                                          "Flight mode change failed"]


def test_the_battery_empties_with_driving_only(bench):
    b = bench(battery_s=100.0)
    b.advance(5.0)
    assert b.rover.battery_fraction() == 1.0                          # standing still
    b.rover.driven_s = 25.0
    assert b.rover.battery_fraction() == 0.75


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_the_personality_is_resolved_once_by_the_spec_and_handed_to_every_part(bench, flavour):
    from fleet.mock.flavours import personality_of

    r = bench(flavour=flavour).rover
    assert r.spec.personality is personality_of(flavour) and "personality" not in r.spec.to_json()
    parts = (r, r.mission, r.nav, r.streams, r.param_table)
    assert all(p.personality is r.spec.personality for p in parts), [type(p).__name__ for p in parts]

"""The rover's own messages on the wire: its identity (HEARTBEAT, AUTOPILOT_VERSION) as Rover 4.7 SITL sends it."""

from __future__ import annotations


def test_ardupilot_heartbeat_identity(ardupilot, gcs):
    g = gcs(ardupilot.url)
    hb = g.recv("HEARTBEAT", 3, sysid=1)
    assert hb is not None and hb.get_srcComponent() == 1
    assert (hb.type, hb.autopilot, hb.custom_mode) == (10, 3, 0)   # GROUND_ROVER, ARDUPILOTMEGA, MANUAL
    assert (hb.base_mode, hb.system_status) == (65, 4)   # custom + manual input, disarmed; ACTIVE (Rover 4.7)


def test_the_heartbeat_names_the_flavour_and_the_state(bench):
    from fleet.mock.messages import BUILDERS

    booting = bench(ekf_ready_s=5.0)
    hb = BUILDERS[0](booting.rover)
    assert (hb.type, hb.autopilot, hb.custom_mode, hb.system_status) == (10, 3, 16, 2)  # INITIALISING: CALIBRATING
    px4 = BUILDERS[0](bench(flavour="px4").rover)
    assert px4.autopilot == 12 and px4.custom_mode == (4 << 16) | (3 << 24) and px4.system_status == 3  # STANDBY


def test_what_a_rover_cannot_say_yet_it_does_not_send(bench):
    from fleet.mock import modes as md
    from fleet.mock.messages import BUILDERS

    booting = bench(ekf_ready_s=5.0)
    assert BUILDERS[242](booting.rover) is None                     # no HOME_POSITION before the EKF has one
    assert BUILDERS[62](booting.rover) is None                      # NAV_CONTROLLER_OUTPUT only in autopilot modes
    assert BUILDERS[193](bench(flavour="px4").rover) is None         # EKF_STATUS_REPORT: ArduPilot's
    ready = bench()
    ready.rover.mode = md.GUIDED
    assert BUILDERS[62](ready.rover) is not None


def test_version_and_mission_current_as_sitl_reports_them(bench):
    from fleet.mock.messages import BUILDERS, MISSION_STATE_NO_MISSION

    b = bench(sysid=7)
    version = BUILDERS[148](b.rover)
    assert version.flight_sw_version == (4 << 24) | (7 << 16) and version.uid == 0x4D4F434B00000007
    current = BUILDERS[42](b.rover)
    assert current.mission_state == MISSION_STATE_NO_MISSION and current.total == 0xFFFF

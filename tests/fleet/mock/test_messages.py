"""The rover's own messages on the wire: its identity (HEARTBEAT, AUTOPILOT_VERSION) as Rover 4.7 SITL sends it."""

from __future__ import annotations


def test_ardupilot_heartbeat_identity(ardupilot, gcs):
    g = gcs(ardupilot.url)
    hb = g.recv("HEARTBEAT", 3, sysid=1)
    assert hb is not None and hb.get_srcComponent() == 1
    assert (hb.type, hb.autopilot, hb.custom_mode) == (10, 3, 0)   # GROUND_ROVER, ARDUPILOTMEGA, MANUAL
    assert (hb.base_mode, hb.system_status) == (65, 4)   # custom + manual input, disarmed; ACTIVE (Rover 4.7)

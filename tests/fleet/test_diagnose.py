"""Which side is silent when a vehicle does not come up."""

from fleet.diagnose import why_not_up
from fleet.records import VehicleStatus


def test_each_silence_is_named():
    assert "its bridge is not on Zenoh" in why_not_up("ugv2", False, None)
    st = VehicleStatus(vehicle="ugv2", sysid=2, time_ns=1)
    assert why_not_up("ugv2", False, st, "udpout:127.0.0.1:9") == (
        "no MAVLink heartbeat at udpout:127.0.0.1:9 (its bridge is on Zenoh and hears nothing from system 2)")
    other = VehicleStatus(vehicle="ugv2", sysid=2, time_ns=1, heard_sysids=(1, 3))
    assert "no MAVLink heartbeat from system 2, but from system 1, 3: a wrong sysid" in why_not_up("ugv2", False, other)
    stale = VehicleStatus(vehicle="ugv2", sysid=2, time_ns=1, last_heartbeat_ns=5, heartbeat_fresh=False)
    assert "heartbeat has stopped" in why_not_up("ugv2", False, stale)
    fresh = VehicleStatus(vehicle="ugv2", sysid=2, time_ns=1, last_heartbeat_ns=5, heartbeat_fresh=True)
    assert why_not_up("ugv2", True, fresh) == "no position yet (no GPS fix or EKF position)"


def test_heard_systems_survive_the_json():
    st = VehicleStatus(vehicle="ugv2", sysid=2, time_ns=1, heard_sysids=(1, 3))
    assert VehicleStatus.from_json(st.to_json()) == st

"""When a lost rover counts as back (fleet.readmit.ReadmitWatch, issue 12): heard steadily for a
while, its fault cleared, only so often. Whole runs with a link cut and re-admission:
tests/app/test_readmit.py."""

from __future__ import annotations

import pytest

from fleet.readmit import ReadmitWatch
from fleet.records import VehicleStatus

S = 1_000_000_000


def _status(v="ugv2", fresh=True, x=1.0):
    return VehicleStatus(vehicle=v, sysid=2, time_ns=1, x_m=x, y_m=2.0, heartbeat_fresh=fresh, last_heartbeat_ns=1)


def test_a_lost_vehicle_counts_as_back_after_being_heard_steadily_and_only_so_often():
    w = ReadmitWatch(confirm_s=1.0, max_per_vehicle=1)
    assert not w.heard(_status(), 0, token_present=False)        # status without its token: not yet
    assert not w.heard(_status(), 1 * S, token_present=True)     # heard again from now on
    assert not w.heard(_status(fresh=False), int(1.5 * S), True)  # autopilot still stale: starts over
    assert not w.heard(_status(), 2 * S, True)
    assert not w.heard(_status(), int(2.9 * S), True)
    assert w.heard(_status(), 3 * S, True)                        # 1 s steadily: back
    assert not w.heard(_status(), int(3.1 * S), True)             # said once
    w.readmitted("ugv2")
    assert w.count("ugv2") == 1
    assert not w.heard(_status(), 10 * S, True) and not w.heard(_status(), 20 * S, True)  # at most once
    with pytest.raises(ValueError):
        ReadmitWatch(confirm_s=-1)


def test_a_rover_reporting_a_collision_is_not_taken_back_until_its_fault_is_cleared():
    import dataclasses

    w = ReadmitWatch(confirm_s=1.0, max_per_vehicle=1)
    crashed = dataclasses.replace(_status(), fault="Collision with system 5, centres 0.60 m apart")
    assert not w.heard(crashed, 0, True) and not w.heard(crashed, 5 * S, True)   # heard steadily, still out
    assert not w.heard(_status(), 6 * S, True) and w.heard(_status(), 7 * S, True)  # armed again: back

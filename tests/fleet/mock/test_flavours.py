"""fleet.mock.flavours: every flavour has one personality, and each personality holds together."""

from __future__ import annotations

import pytest

from fleet.mock import RoverSpec
from fleet.mock import modes as md
from fleet.mock.errors import MockSpecError
from fleet.mock.flavours import PERSONALITIES, personality_of
from fleet.mock.personality import Flavour
from fleet.mock.streams import STREAM_GROUPS

HOME = dict(home_lat_deg=47.3977, home_lon_deg=8.5456)


def test_every_flavour_has_its_personality_and_no_other():
    assert set(PERSONALITIES) == set(Flavour)
    for flavour in Flavour:
        assert personality_of(flavour).flavour is flavour
        assert personality_of(str(flavour)) is personality_of(flavour)
    with pytest.raises(MockSpecError, match="'inav'"):
        personality_of("inav")


@pytest.mark.parametrize("flavour", list(Flavour))
def test_every_mode_round_trips_through_its_custom_mode_number(flavour):
    p = personality_of(flavour)
    for mode in p.modes:
        if p.boots_initialising and mode == md.INITIALISING:
            continue   # where Rover boots: reported, never selected
        assert p.mode_from_custom(p.custom_mode(mode), None) == mode, (flavour, mode)
    assert p.boot_mode in p.modes


@pytest.mark.parametrize("flavour", list(Flavour))
def test_base_mode_says_armed_and_custom(flavour):
    p = personality_of(flavour)
    armed = p.base_mode(md.AUTO, True)
    assert armed & md.MAV_MODE_FLAG_SAFETY_ARMED and armed & md.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not p.base_mode(md.AUTO, False) & md.MAV_MODE_FLAG_SAFETY_ARMED


@pytest.mark.parametrize("flavour", list(Flavour))
def test_a_personality_holds_together(flavour):
    p = personality_of(flavour)
    names = [name for name, _ in p.params]
    assert len(names) == len(set(names))
    assert set(p.speed_params) <= set(names) and p.radius_param in names
    assert p.home_at_seq0 == (p.first_mission_index == 1)          # home takes slot 0, the mission starts after
    assert p.upload_commit in p.upload_commits
    assert {group for group, _ in p.stream_rates_hz} == set(STREAM_GROUPS)
    assert {16, 17, 19, 20} <= p.nav_commands                        # WAYPOINT, LOITER_UNLIM, LOITER_TIME, RTL
    assert p.upload_retry_s < p.upload_cancel_s


@pytest.mark.parametrize("flavour", list(Flavour))
def test_the_spec_takes_its_flavours_own_upload_commit(flavour):
    p = personality_of(flavour)
    assert RoverSpec(sysid=1, flavour=flavour, **HOME).commit == p.upload_commit
    for commit in ("atomic", "in_place"):
        if commit in p.upload_commits:
            assert RoverSpec(sysid=1, flavour=flavour, upload_commit=commit, **HOME).commit == commit
        else:
            with pytest.raises(MockSpecError, match=commit):
                RoverSpec(sysid=1, flavour=flavour, upload_commit=commit, **HOME)


@pytest.mark.parametrize("flavour", list(Flavour))
def test_the_rover_on_the_wire_is_its_personality(bench, flavour):
    p = personality_of(flavour)
    b = bench(flavour=flavour)
    sent = b.advance(1.0)
    heartbeat = next(m for m in sent if m.get_type() == "HEARTBEAT")
    assert heartbeat.autopilot == p.autopilot_id
    assert (heartbeat.custom_mode, heartbeat.base_mode) == (p.custom_mode(p.boot_mode), p.base_mode(p.boot_mode, False))
    assert next(m for m in sent if m.get_type() == "GPS_RAW_INT").fix_type == p.gps_fix_type
    assert any(m.get_type() == "EKF_STATUS_REPORT" for m in sent) == p.sends_ekf_status
    ack = b.command(400, 1)                                         # COMPONENT_ARM_DISARM
    assert ack.result == 0 and [m.text for m in ack.after if m.get_type() == "STATUSTEXT"] == [p.armed_text]
    out = b.handle(b.gcs.mission_count_encode(1, 1, p.first_mission_index + 1, 0))
    out += b.advance(0.1)
    requests = [m for m in out if m.get_type() in ("MISSION_REQUEST", "MISSION_REQUEST_INT")]
    assert requests and requests[0].seq == 0
    assert requests[0].get_type() == ("MISSION_REQUEST_INT" if p.requests_items_as_int else "MISSION_REQUEST")

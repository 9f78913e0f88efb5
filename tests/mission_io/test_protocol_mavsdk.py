"""Our uploader against MAVSDK's vehicle side (mission_raw_server), which nobody here wrote."""

import time

import pytest

from mission_io.errors import MissionError, MissionTimeoutError
from mission_io.items import Mission, RawItem, Waypoint
from mission_io.protocol import clear_mission, download_mission, upload_mission


def _mission(n: int, flavour: str = "px4") -> Mission:
    wps = [Waypoint(47.0 + 1e-5 * i, 8.0 - 1e-5 * i, 0.0, 2.0 if i == 0 else None, 3.0 if i % 7 == 0 else 0.0)
           for i in range(n)]
    return Mission.from_waypoints("ugv1", wps, flavour)


def _raw(item) -> RawItem:
    return RawItem(item.seq, item.frame, item.command, item.current, item.autocontinue, item.param1,
                   item.param2, item.param3, item.param4, item.x, item.y, item.z, item.mission_type)


def test_upload_arrives_intact_and_reads_back(mavsdk_vehicle, mavsdk_link):
    mission = _mission(100)
    before = len(mavsdk_vehicle.incoming)
    progress = []
    result = upload_mission(mavsdk_link, 1, mission, timeout_s=0.5, retries=3,
                            progress=lambda step, done, total: progress.append((step, done, total)))
    assert result.verified and result.items == 101 and not result.ack_lost
    got = mavsdk_vehicle.wait_missions(before + 1)[-1]
    assert int(got[0]) == 1  # MissionRawServerResult.SUCCESS
    assert len(got[1]) == len(mission.items)
    for ours, theirs in zip(mission.items, got[1]):
        assert ours.same_as(_raw(theirs)), ours.differences(_raw(theirs))
    assert progress[0] == ("upload", 1, 101) and progress[-1] == ("upload", 101, 101)
    back = download_mission(mavsdk_link, 1, timeout_s=0.5, retries=3, flavour="px4")
    assert [i.x for i in back.items] == [i.x for i in mission.items]
    assert all(a.same_as(b, ignore=("current",)) for a, b in zip(mission.items, back.items))


def test_clear_empties_the_vehicle(mavsdk_vehicle, mavsdk_link):
    upload_mission(mavsdk_link, 1, _mission(5), timeout_s=0.5, retries=3)
    clears = mavsdk_vehicle.clears
    clear_mission(mavsdk_link, 1, timeout_s=0.5, retries=3)
    deadline = time.monotonic() + 2
    while mavsdk_vehicle.clears == clears and time.monotonic() < deadline:
        time.sleep(0.01)
    assert mavsdk_vehicle.clears == clears + 1
    assert download_mission(mavsdk_link, 1, timeout_s=0.5, retries=3).items == ()


def test_taps_see_every_frame_byte_for_byte(mavsdk_link):
    from mission_io.link import mavutil

    frames = []
    handle = mavsdk_link.add_tap(lambda direction, sysid, raw, t_ns: frames.append((direction, sysid, raw, t_ns)))
    try:
        upload_mission(mavsdk_link, 1, _mission(10), timeout_s=0.5, retries=3, verify=False)
    finally:
        mavsdk_link.remove_tap(handle)
    parser = mavutil.mavlink.MAVLink(None)
    tx = [parser.parse_buffer(raw)[0] for d, _, raw, _ in frames if d == "tx"]
    rx = [(s, parser.parse_buffer(raw)[0]) for d, s, raw, _ in frames if d == "rx"]
    items_sent = [m for m in tx if m.get_type() == "MISSION_ITEM_INT"]
    assert [m.seq for m in items_sent] == list(range(11))
    first = next(m for m in tx if m.get_type() != "HEARTBEAT")
    assert first.get_type() == "MISSION_COUNT" and first.count == 11 and first.target_system == 1
    assert any(m.get_type() == "MISSION_ACK" and s == 1 for s, m in rx)
    assert sum(m.get_type() == "MISSION_REQUEST_INT" for _, m in rx) == 11
    assert all(isinstance(t, int) and t > 1_600_000_000 * 10**9 for _, _, _, t in frames)


def test_a_system_that_is_not_there_is_named(mavsdk_link):
    with pytest.raises(MissionTimeoutError, match=r"ugv9 \(system 3\): upload failed: no heartbeat from system 3"):
        upload_mission(mavsdk_link, 3, _mission(3), vehicle="ugv9", heartbeat_timeout_s=0.3)


def test_mission_error_is_one_line_naming_vehicle_step_and_result():
    err = MissionError("ugv2 (system 2)", "upload", "MAV_MISSION_DENIED", mission_state="cleared",
                       detail="on MISSION_COUNT")
    text = str(err)
    assert "\n" not in text
    assert text.startswith("ugv2 (system 2): upload failed: MAV_MISSION_DENIED (on MISSION_COUNT)")
    assert "cleared" in text
    assert isinstance(err, RuntimeError)

"""The mock on the wire, seen by a pymavlink ground station: ArduPilot Rover 4.x quirks and PX4."""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from fleet.mock import MockFleet, RoverSpec

LAT, LON, ALT = 47.3977, 8.5456, 488.25
HOME = dict(home_lat_deg=LAT, home_lon_deg=LON, home_alt_m=ALT)
MISSION_REQUEST_TYPES = {"MISSION_REQUEST", "MISSION_REQUEST_INT"}


@pytest.fixture(scope="module")
def ardupilot():
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME)]) as fleet:
        yield fleet.rovers[0]


def test_ardupilot_heartbeat_identity(ardupilot, gcs):
    g = gcs(ardupilot.url)
    hb = g.recv("HEARTBEAT", 3, sysid=1)
    assert hb is not None and hb.get_srcComponent() == 1
    assert (hb.type, hb.autopilot, hb.custom_mode) == (10, 3, 0)   # GROUND_ROVER, ARDUPILOTMEGA, MANUAL
    assert (hb.base_mode, hb.system_status) == (65, 4)   # custom + manual input, disarmed; ACTIVE (Rover 4.7)


def test_ardupilot_upload_quirks_and_readback(ardupilot, gcs):
    g = gcs(ardupilot.url)
    items = [g.item(1, 0, 0.0, 0.0, frame=6, current=1, z=50.0),                     # "home": ignored
             g.item(1, 1, LAT + 1e-4, LON, frame=6, params=(5.7, 3.0, 1.0, math.nan), z=1.234),
             g.item(1, 2, LAT + 2e-4, LON, frame=5, z=10.0),
             g.item(1, 3, 0, 0, frame=2, command=178, params=(1.0, 3.5, -1.0, 0.0))]
    result, kinds = g.upload(1, items)
    assert result == 0
    assert set(kinds) == {"MISSION_REQUEST"}     # ArduPilot asks with the deprecated float request
    assert g.recv("STATUSTEXT", 2, cond=lambda m: "Flight plan received" in m.text, sysid=1) is not None
    back = g.download(1)
    assert [(m.seq, m.frame, m.command) for m in back] == [(0, 0, 16), (1, 3, 16), (2, 0, 16), (3, 0, 178)]
    home = back[0]
    assert (home.x, home.y, home.z) == (round(LAT * 1e7), round(LON * 1e7), pytest.approx(ALT))
    assert (back[1].param1, back[1].param2, back[1].param3, back[1].param4) == (5.0, 0.0, 0.0, 0.0)
    assert back[1].z == pytest.approx(1.23, abs=1e-5)
    assert (back[3].param1, back[3].param2, back[3].param3, back[3].x) == (1.0, 3.5, -1.0, 0)
    # a float request is answered with a float MISSION_ITEM (degrees, not 1e-7)
    g.mav.mission_request_send(1, 1, 2, 0)
    floaty = g.recv("MISSION_ITEM", 2, sysid=1)
    assert floaty.x == pytest.approx(LAT + 2e-4, abs=1e-5)
    # beyond the end: the count again, then MAV_MISSION_ERROR
    g.mav.mission_request_int_send(1, 1, 9, 0)
    assert g.recv("MISSION_COUNT", 2, sysid=1).count == 4
    assert g.recv("MISSION_ACK", 2, sysid=1).type == 1


@pytest.mark.parametrize("bad, result", [
    (dict(frame=1), 2),                                  # LOCAL_NED: MAV_MISSION_UNSUPPORTED_FRAME
    (dict(command=31337), 3),                            # unknown command: MAV_MISSION_UNSUPPORTED
    (dict(params=(math.nan, 0.0, 0.0, 0.0)), 6),         # NaN hold time: MAV_MISSION_INVALID_PARAM1
])
def test_ardupilot_refuses_items_it_cannot_fly_and_keeps_the_old_mission(ardupilot, gcs, bad, result):
    g = gcs(ardupilot.url)
    good = [g.item(1, i, LAT + i * 1e-4, LON, current=int(i == 0)) for i in range(3)]
    assert g.upload(1, good)[0] == 0
    new = [g.item(1, 0, LAT, LON, current=1), g.item(1, 1, LAT, LON), g.item(1, 2, LAT + 1e-3, LON, **bad),
           g.item(1, 3, LAT, LON)]
    assert g.upload(1, new)[0] == result
    back = g.download(1)
    assert len(back) == 3 and back[2].x == round((LAT + 2e-4) * 1e7)


def test_ardupilot_clear_all_reads_back_empty_and_too_many_items_no_space(ardupilot, gcs):
    g = gcs(ardupilot.url)
    assert g.upload(1, [g.item(1, i, LAT, LON, current=int(i == 0)) for i in range(2)])[0] == 0
    g.mav.mission_clear_all_send(1, 1, 0)
    assert g.recv("MISSION_ACK", 2, sysid=1).type == 0
    g.mav.mission_request_list_send(1, 1, 0)
    assert g.recv("MISSION_COUNT", 2, sysid=1).count == 0
    g.mav.mission_count_send(1, 1, 701, 0)
    assert g.recv("MISSION_ACK", 2, sysid=1).type == 4    # MAV_MISSION_NO_SPACE
    g.mav.command_long_send(1, 1, 176, 0, 1, 10, 0, 0, 0, 0, 0)   # AUTO without a mission
    assert g.recv("COMMAND_ACK", 2, sysid=1).result == 4
    assert g.recv("STATUSTEXT", 2, cond=lambda m: "No Mission" in m.text, sysid=1) is not None


def test_requests_answered_every_command_acknowledged_message_interval(ardupilot, gcs):
    g = gcs(ardupilot.url)
    assert g.command(1, 512, 148).result == 0                       # REQUEST_MESSAGE AUTOPILOT_VERSION
    version = g.recv("AUTOPILOT_VERSION", 2, sysid=1)
    assert version.capabilities & 4 and version.capabilities & 8192     # MISSION_INT, MAVLINK2
    assert g.command(1, 512, 242).result == 0                       # HOME_POSITION
    home = g.recv("HOME_POSITION", 2, sysid=1)
    assert (home.latitude, home.longitude, home.altitude) == (round(LAT * 1e7), round(LON * 1e7), 488250)
    assert g.command(1, 31000).result == 3                          # unknown: MAV_RESULT_UNSUPPORTED
    assert g.command(1, 511, 33, 50_000).result == 0                # GLOBAL_POSITION_INT at 20 Hz
    g.drain()
    fast = g.collect("GLOBAL_POSITION_INT", 1.0, sysid=1)
    assert g.command(1, 511, 33, -1).result == 0                    # ... then off
    g.drain()
    off = g.collect("GLOBAL_POSITION_INT", 0.6, sysid=1)
    assert g.command(1, 511, 33, 0).result == 0                     # back to the default 5 Hz
    assert len(fast) >= 12 and len(off) == 0


def test_set_mode_message_and_command(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.mav.set_mode_send(1, 1, 0)                                     # SET_MODE MANUAL
    assert g.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == 0, sysid=1) is not None
    assert g.command(1, 176, 1, 4).result == 0                       # DO_SET_MODE HOLD
    assert g.recv("HEARTBEAT", 3, cond=lambda m: m.custom_mode == 4, sysid=1) is not None


@pytest.fixture
def px4(gcs):
    with MockFleet.spawn([RoverSpec(sysid=3, flavour="px4", **HOME)], transport="tcp") as fleet:
        yield gcs(fleet.rovers[0].url)


def test_px4_wire(px4):
    g = px4
    hb = g.recv("HEARTBEAT", 3, sysid=3)
    assert hb.autopilot == 12 and hb.custom_mode == (4 << 16) | (3 << 24)   # AUTO.LOITER
    items = [g.item(3, i, LAT + i * 1e-4, LON, frame=3 if i == 1 else 6, current=int(i == 0),
                    params=(0.0, 1.5, 0.0, 0.0)) for i in range(3)]
    result, kinds = g.upload(3, items)
    assert result == 0 and set(kinds) == {"MISSION_REQUEST_INT"}
    back = g.download(3)
    assert [(m.seq, m.frame, m.x) for m in back] == [(i, 6, round((LAT + i * 1e-4) * 1e7)) for i in range(3)]
    assert all(m.param2 == 1.5 for m in back)


def test_messages_for_other_systems_are_ignored(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME), RoverSpec(sysid=2, **HOME)], shared_port=True) as fleet:
        g = gcs(fleet.rovers[0].url)
        assert g.command(2, 400, 1).result == 0                      # arm sysid 2 only
        armed = {}
        deadline = time.monotonic() + 3
        while len(armed) < 2 and time.monotonic() < deadline:
            hb = g.recv("HEARTBEAT", 1)
            if hb is not None and hb.get_srcSystem() in (1, 2):
                armed[hb.get_srcSystem()] = bool(hb.base_mode & 128)
        assert armed == {1: False, 2: True}
        assert g.upload(1, [g.item(1, i, LAT, LON, current=int(i == 0)) for i in range(5)])[0] == 0
        g.mav.mission_request_list_send(2, 1, 0)
        assert g.recv("MISSION_COUNT", 2, sysid=2).count == 1          # sysid 2: still just its home


def _abandon(url: str, gcs_factory) -> dict:
    """Upload 3 items, then start a 6-item upload, answer two requests and go silent."""
    g = gcs_factory(url)
    old = [g.item(1, i, LAT + i * 1e-4, LON, current=int(i == 0)) for i in range(3)]
    assert g.upload(1, old)[0] == 0
    new = [g.item(1, i, LAT - i * 1e-4, LON, current=int(i == 0)) for i in range(6)]
    g.mav.mission_count_send(1, 1, 6, 0)
    for _ in range(2):
        req = g.recv(MISSION_REQUEST_TYPES, 2, sysid=1)
        g.mav.send(new[req.seq])
    silent_from = time.monotonic()
    requests, ack, text = [], None, None
    while (ack is None or text is None) and time.monotonic() - silent_from < 12:
        msg = g.recv(MISSION_REQUEST_TYPES | {"MISSION_ACK", "STATUSTEXT"}, 0.5, sysid=1)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            ack = (msg.type, time.monotonic() - silent_from)
        elif msg.get_type() == "STATUSTEXT":
            text = text or msg.text
        else:
            requests.append((msg.seq, time.monotonic() - silent_from))
    return dict(requests=requests, ack=ack, text=text, back=g.download(1))


def test_abandoned_upload_rerequested_then_cancelled_in_place_is_mixed_atomic_keeps_old(gcs):
    specs = [RoverSpec(sysid=1, upload_commit="atomic", **HOME), RoverSpec(sysid=1, **HOME)]
    fleets = [MockFleet.spawn([s]) for s in specs]
    try:
        with ThreadPoolExecutor(2) as pool:
            atomic, in_place = pool.map(lambda f: _abandon(f.rovers[0].url, gcs), fleets)
    finally:
        for f in fleets:
            f.close()
    for run in (atomic, in_place):
        seqs = [s for s, _ in run["requests"]]
        assert seqs and set(seqs) == {2}, run["requests"]           # the missing item, again and again
        gaps = [b - a for (_, a), (_, b) in zip(run["requests"], run["requests"][1:])]
        assert all(0.8 < gap < 3.0 for gap in gaps), gaps            # about once a second (no sooner; a loaded machine may be late)
        assert run["ack"][0] == 15 and 7.5 < run["ack"][1] < 20      # OPERATION_CANCELLED after ~8 s (never sooner)
        assert run["text"] == "Mission upload timeout"
    old_lat2 = round((LAT + 2e-4) * 1e7)
    assert [m.x for m in atomic["back"]][1:] == [round((LAT + 1e-4) * 1e7), old_lat2]
    # ArduPilot's own storage (the default): item 1 already overwritten, item 2 still the old one
    assert [m.x for m in in_place["back"]][1:] == [round((LAT - 1e-4) * 1e7), old_lat2]


def test_parameters_read_and_set(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.mav.param_request_list_send(1, 1)
    values = {m.param_id: m.param_value for m in g.collect("PARAM_VALUE", 0.5, sysid=1)}
    assert values["MAV_SYSID"] == 1 and values["MAV_GCS_SYSID"] == 255 and "SYSID_THISMAV" not in values
    assert values["WP_RADIUS"] == 1.0 and values["WP_SPEED"] == 2.0
    g.mav.param_set_send(1, 1, b"WP_SPEED", 3.5, 9)
    assert g.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "WP_SPEED", sysid=1).param_value == 3.5
    g.mav.param_request_read_send(1, 1, b"WP_SPEED", -1)
    assert g.recv("PARAM_VALUE", 2, sysid=1).param_value == 3.5
    g.mav.param_set_send(1, 1, b"WP_SPEED", 2.0, 9)
    assert g.recv("PARAM_VALUE", 2, cond=lambda m: m.param_id == "WP_SPEED", sysid=1).param_value == 2.0


def test_items_outside_an_upload_and_guided_waypoints(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.mav.send(g.item(1, 1, LAT, LON))                                   # no upload open
    assert g.recv("MISSION_ACK", 2, sysid=1).type == 1                   # MAV_MISSION_ERROR
    g.mav.send(g.item(1, 0, LAT + 1e-4, LON, current=2))                # guided waypoint, not in GUIDED
    assert g.recv("MISSION_ACK", 2, sysid=1).type == 1
    assert g.command(1, 176, 1, 15).result == 0                          # GUIDED
    g.mav.send(g.item(1, 0, LAT + 1e-4, LON, current=2))
    assert g.recv("MISSION_ACK", 2, sysid=1).type == 0
    assert g.command(1, 176, 1, 4).result == 0                           # back to HOLD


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


def test_streams_at_1_hz_until_asked_request_data_stream_and_message_interval(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.drain()
    assert 1 <= len(g.collect("GLOBAL_POSITION_INT", 2.0, sysid=1)) <= 3     # 1 Hz, as Rover 4.7 SITL (not faster)
    g.mav.request_data_stream_send(1, 1, 6, 10, 1)                           # POSITION at 10 Hz
    time.sleep(0.2)
    g.drain()
    assert len(g.collect("LOCAL_POSITION_NED", 2.0, sysid=1)) >= 8       # 10 Hz asked: far more than 1 Hz
    assert g.command(1, 511, 33, 500_000).result == 0                        # one message: 2 Hz
    g.mav.command_long_send(1, 1, 510, 0, 33, 0, 0, 0, 0, 0, 0)             # answered before its ACK
    assert g.recv("MESSAGE_INTERVAL", 2, sysid=1).interval_us == 500_000
    assert g.command(1, 511, 33, 0).result == 0                              # 0: the group's 10 Hz again
    g.mav.command_long_send(1, 1, 510, 0, 33, 0, 0, 0, 0, 0, 0)
    assert g.recv("MESSAGE_INTERVAL", 2, sysid=1).interval_us == 100_000
    g.mav.request_data_stream_send(1, 1, 6, 0, 0)                            # stop POSITION
    time.sleep(0.2)
    g.drain()
    assert g.collect("GLOBAL_POSITION_INT", 1.2, sysid=1) == []
    g.mav.request_data_stream_send(1, 1, 6, 1, 1)                            # back to 1 Hz


def test_upload_pace_about_20_ms_an_item_by_default(ardupilot, gcs):
    g = gcs(ardupilot.url)
    items = [g.item(1, i, LAT + i * 1e-5, LON, current=int(i == 0)) for i in range(26)]
    t0 = time.monotonic()
    assert g.upload(1, items)[0] == 0
    per_item_ms = (time.monotonic() - t0) / 25 * 1000
    assert 18 <= per_item_ms < 200, per_item_ms  # never faster than the pace


def test_upload_pace_follows_the_time_scale_as_sitl_speedup_does(gcs):
    """20 simulated ms an item: at time scale 8 the wall pace is 2.5 ms, as ArduPilot SITL's
    upload quickens with SPEEDUP. Judged against a real-time rover in the same run (each item
    costs the pace plus the same round trip, so the ratio holds on a loaded machine)."""
    specs = [RoverSpec(sysid=1, time_scale=1.0, **HOME), RoverSpec(sysid=2, time_scale=8.0, **HOME)]
    per_item_ms = {}
    with MockFleet.spawn(specs) as fleet:
        for rover in fleet.rovers:
            g = gcs(rover.url)
            items = [g.item(rover.sysid, i, LAT + i * 1e-5, LON, current=int(i == 0)) for i in range(31)]
            t0 = time.monotonic()
            assert g.upload(rover.sysid, items)[0] == 0
            per_item_ms[rover.sysid] = (time.monotonic() - t0) / 30 * 1000
    assert per_item_ms[1] >= 18 and per_item_ms[2] >= 2.2, per_item_ms  # never faster than the pace
    assert per_item_ms[2] < 0.6 * per_item_ms[1], per_item_ms  # quicker by the time scale

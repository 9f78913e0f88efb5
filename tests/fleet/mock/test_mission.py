"""The mission protocol on the wire: ArduPilot's upload quirks and storage, PX4's, abandoned uploads,
the upload pace, a refused upload."""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from fleet.mock import MockFleet, RoverSpec


LAT, LON, ALT = 47.3977, 8.5456, 488.25
HOME = dict(home_lat_deg=LAT, home_lon_deg=LON, home_alt_m=ALT)
FLAT_HOME = dict(home_lat_deg=LAT, home_lon_deg=LON)


MISSION_REQUEST_TYPES = {"MISSION_REQUEST", "MISSION_REQUEST_INT"}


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


def test_refuse_next_upload_once(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, refuse_next_upload=True, **FLAT_HOME)]) as fleet:
        g = gcs(fleet.rovers[0].url)
        items = [g.item(1, i, LAT, LON, current=int(i == 0)) for i in range(3)]
        assert g.upload(1, items)[0] == 14       # MAV_MISSION_DENIED
        assert g.upload(1, items)[0] == 0

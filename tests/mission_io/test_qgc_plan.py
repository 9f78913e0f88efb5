"""mission_io.qgc_plan: QGroundControl .plan files (and the WPL round trip beside them), as QGC and MAVSDK read them."""

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission_io.convert import plan_to_missions
from mission_io.errors import MissionFileError
from mission_io.geodesy import GeoFrame
from mission_io.items import Mission, Waypoint
from mission_io.qgc_plan import read_qgc_plan, write_qgc_plan
from mission_io.wpl import read_wpl, write_wpl

FRAME = GeoFrame(47.397742, 8.545594, 488.0, bearing_deg=20.0)

waypoints = st.lists(
    st.builds(Waypoint,
              latitude_deg=st.floats(-89, 89), longitude_deg=st.floats(-179.9, 179.9),
              relative_altitude_m=st.floats(-50, 50),
              speed_m_s=st.one_of(st.none(), st.floats(0.1, 20)),
              hold_s=st.one_of(st.just(0.0), st.floats(0, 600))),
    min_size=1, max_size=20)


@settings(max_examples=40, deadline=None)
@given(wps=waypoints, flavour=st.sampled_from(["ardupilot", "px4"]), home_alt=st.floats(-100, 4000))
def test_plan_and_wpl_round_trips_are_lossless(tmp_path_factory, wps, flavour, home_alt):
    d = tmp_path_factory.mktemp("rt")
    m = Mission.from_waypoints("ugv7", wps, flavour, home_alt_m=home_alt)
    back = read_qgc_plan(write_qgc_plan(m, d / "ugv7.plan"))
    assert back.items == m.items and back.flavour == flavour and back.vehicle_id == "ugv7"
    back = read_wpl(write_wpl(m, d / "ugv7.waypoints"), flavour=flavour)
    assert back.items == m.items and back.vehicle_id == "ugv7"


def test_plan_file_is_what_qgroundcontrol_writes(tmp_path, small_plan):
    m = plan_to_missions(small_plan, FRAME, "ardupilot", speed_m_s=2.0)["ugv1"]
    doc = json.loads(write_qgc_plan(m, tmp_path / "ugv1.plan").read_text())
    assert doc["fileType"] == "Plan"
    mission = doc["mission"]
    assert mission["firmwareType"] == 3 and mission["vehicleType"] == 10
    assert len(mission["items"]) == len(m.items) - 1  # home is plannedHomePosition
    assert mission["plannedHomePosition"][:2] == pytest.approx([m.items[0].x / 1e7, m.items[0].y / 1e7])
    wp = mission["items"][1]
    assert wp["frame"] == 3 and wp["command"] == 16 and wp["params"][3] == 0.0
    assert wp["params"][4] == m.items[2].x / 1e7
    px4 = plan_to_missions(small_plan, FRAME, "px4")["ugv1"]
    doc = json.loads(write_qgc_plan(px4, tmp_path / "px4.plan").read_text())
    assert doc["mission"]["firmwareType"] == 12 and len(doc["mission"]["items"]) == len(px4.items)
    assert doc["mission"]["items"][0]["params"][3] is None  # NaN yaw written as null, as QGC does


def _as_raw(item):
    from mission_io.items import RawItem

    return RawItem(item.seq, item.frame, item.command, item.current, item.autocontinue, item.param1,
                   item.param2, item.param3, item.param4, item.x, item.y, item.z, item.mission_type)


def test_mavsdk_imports_our_plan_files_with_the_same_items(tmp_path, small_plan, mavsdk_gcs):
    flavour, gcs = mavsdk_gcs
    m = plan_to_missions(small_plan, FRAME, flavour, speed_m_s=2.0, dwell_s=4.0)["ugv1"]
    path = write_qgc_plan(m, tmp_path / "ugv1.plan")
    imported = gcs.mission_raw.import_qgroundcontrol_mission(str(path)).mission_items
    assert len(imported) == len(m.items)
    for ours, theirs in zip(m.items, imported):
        # MAVSDK marks the first item current and keeps the file's non-INT frame numbers
        assert ours.same_as(_as_raw(theirs), ignore=("current",)), ours.differences(_as_raw(theirs))


@pytest.mark.parametrize("text, message", [
    ("not json", "not JSON"), ('{"fileType": "Mission"}', "fileType"), ('{"fileType": "Plan"}', "mission.items"),
    ('{"fileType": "Plan", "mission": {"items": [], "plannedHomePosition": [1]}}', "plannedHomePosition"),
    ('{"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem"}], "plannedHomePosition": [1, 2, 3]}}',
     "SimpleItem"),
])
def test_bad_plan_files_name_the_problem(tmp_path, text, message):
    p = tmp_path / "bad.plan"
    p.write_text(text)
    with pytest.raises(MissionFileError, match=message):
        read_qgc_plan(p)

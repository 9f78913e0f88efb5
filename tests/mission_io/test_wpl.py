"""mission_io.wpl: QGC WPL 110 files, as pymavlink's MAVWPLoader reads them."""

from __future__ import annotations

import math

import pytest

from mission_io.convert import plan_to_missions
from mission_io.errors import MissionFileError
from mission_io.geodesy import GeoFrame
from mission_io.items import Mission, Waypoint
from mission_io.wpl import read_wpl, wpl_text_to_mission, write_wpl

FRAME = GeoFrame(47.397742, 8.545594, 488.0, bearing_deg=20.0)


def test_mavwploader_reads_our_wpl_with_the_same_items(tmp_path, small_plan):
    from mission_io.link import mavutil  # MAVLink 2 set up before pymavlink loads
    from pymavlink import mavwp

    m = plan_to_missions(small_plan, FRAME, "ardupilot", speed_m_s=2.0, dwell_s=4.0)["ugv1"]
    path = write_wpl(m, tmp_path / "ugv1.waypoints")
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == len(m.items)
    for ours, theirs in zip(m.items, (loader.wp(i) for i in range(loader.count()))):
        assert theirs.get_type() == "MISSION_ITEM"
        assert (theirs.seq, theirs.command, theirs.autocontinue) == (ours.seq, ours.command, ours.autocontinue)
        assert theirs.frame in (ours.frame, {6: 3, 5: 0}.get(ours.frame, ours.frame))
        if ours.frame in (0, 6):
            assert round(theirs.x * 1e7) == ours.x and round(theirs.y * 1e7) == ours.y
        for k in (1, 2, 3, 4):
            a, b = getattr(ours, f"param{k}"), getattr(theirs, f"param{k}")
            assert (math.isnan(a) and math.isnan(b)) or a == b
    assert mavutil.mavlink.MAV_CMD_DO_CHANGE_SPEED == loader.wp(1).command


@pytest.mark.parametrize("text, message", [
    ("QGC WPL 100\n", "first line"), ("QGC WPL 110\n0\t1\t2\n", "12"),
    ("QGC WPL 110\n1\t0\t3\t16\t0\t0\t0\t0\t47\t8\t0\t1\n", "seq 1"),
    ("QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\tx\t8\t0\t1\n", "not a number"), ("QGC WPL 110\n", "no items"),
])
def test_bad_wpl_files_name_the_problem(tmp_path, text, message):
    p = tmp_path / "bad.waypoints"
    p.write_text(text)
    with pytest.raises(MissionFileError, match=message):
        read_wpl(p)


def test_missing_file_is_a_file_error(tmp_path):
    with pytest.raises(MissionFileError, match="cannot read"):
        read_wpl(tmp_path / "nope.waypoints")

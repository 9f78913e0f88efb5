"""mission_io.keepout_file: keep-out zones in map metres, or in WGS84 placed on the map by its frame."""

import json

import pytest

from mission_io.errors import MissionFileError
from mission_io.geodesy import GeoFrame
from mission_io.keepout_file import read_keep_out

FRAME = GeoFrame(47.0, 8.0, 400.0)


def test_metres_as_they_are_and_wgs84_placed_by_the_frame(tmp_path):
    square = [[2.0, 2.0], [6.0, 2.0], [6.0, 6.0], [2.0, 6.0]]
    metres = tmp_path / "m.json"
    metres.write_text(json.dumps({"zones": [{"polygon": square}]}))
    assert read_keep_out(metres).zones[0].polygon_m[0] == pytest.approx((2.0, 2.0))
    wgs = tmp_path / "w.json"
    wgs.write_text(json.dumps({"frame": "wgs84", "zones": [{"polygon": [list(FRAME.to_wgs84(x, y)[:2]) for x, y in square]}]}))
    zone = read_keep_out(wgs, FRAME).zones[0]
    assert [c for p in zone.polygon_m for c in p] == pytest.approx([c for p in square for c in p], abs=1e-3)


def test_a_bad_file_is_named(tmp_path):
    p = tmp_path / "k.json"
    p.write_text(json.dumps({"zones": [{"polygon": [[0, 0], [1, 1]]}]}))
    with pytest.raises(MissionFileError, match=r"^keep-out file .*k.json: "):
        read_keep_out(p)

"""tools/sitl_drive.py: the deviation it reports, and a clear refusal where no SITL is found."""

from __future__ import annotations

import numpy as np

from tests.sitl.drive import distance_to_polyline
from tools import sitl_drive


def test_distance_to_polyline_is_the_nearest_point_of_any_segment():
    poly = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]])
    pts = np.array([[2.0, 1.0], [5.0, 1.5], [-3.0, -4.0], [4.0, 3.0]])
    assert np.allclose(distance_to_polyline(pts, poly), [1.0, 1.0, 5.0, 0.0])
    assert np.allclose(distance_to_polyline(pts[:1], poly[:1]), [np.sqrt(5.0)])   # a single point


def test_without_a_sitl_it_says_where_it_looked_and_exits_2(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("MTUSP_SITL_DIR", str(tmp_path / "nowhere"))
    assert sitl_drive.main([str(tmp_path / "plan.json"), str(tmp_path / "map.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "SITL not found at" in err[0] and "nowhere" in err[0], err

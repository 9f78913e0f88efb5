"""tools/mock_separation_run.py: a whole small run (two mock rovers 1 m apart, contact on) and its
separation report from the run's log; bad arguments refused."""

from __future__ import annotations

import json

import pytest

from tools import mock_separation_run


def test_two_rovers_parked_1_m_apart_finish_and_the_log_is_measured(tmp_path, capsys):
    code = mock_separation_run.main([str(tmp_path), "--count", "2", "--time-scale", "10", "--kill", "none",
                                     "--seconds", "2"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "outcome: complete" in out and "COLLIDED" not in out
    report = json.loads((tmp_path / "separation.json").read_text())
    assert report["vehicles"] == ["ugv1", "ugv2"] and report["robot_radius_source"] == "plan"
    pair = report["pairs"][0]
    assert pair["least_gap_m"] <= 0.4 + 0.01            # they started 1 m apart: 0.4 m between the bodies
    assert pair["least_gap_m"] == report["least_gap_m"] and "verdict: separation" in out


@pytest.mark.parametrize("args, needle", [(["--count", "1"], "--count"), (["--kill", "ugv9"], "--kill")])
def test_bad_arguments_are_refused(tmp_path, args, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        mock_separation_run.main([str(tmp_path), *args])
    assert exc.value.code == 2 and needle in capsys.readouterr().err

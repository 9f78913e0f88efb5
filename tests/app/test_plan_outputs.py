"""``mtusp plan``: output paths checked first, files written all or nothing, the vehicle flags."""

import json
import subprocess
import sys

import pytest

from fleet.childenv import child_env

BASE = ["plan", "random-32-32-10", "--range", "8", "--start", "0.5,0.5", "--seconds", "2", "--quiet"]


def _mtusp(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mtusp", *args], capture_output=True, text=True, timeout=180,
                          cwd=cwd, env=child_env())


@pytest.mark.parametrize("target, message", [
    ("nodir/plan.json", "directory"),
    (".", "is a directory"),
])
def test_bad_output_paths_are_refused_before_any_planning(tmp_path, target, message):
    proc = _mtusp(*BASE, "--out", target, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "--out" in lines[0], proc.stderr
    assert "first plan" not in proc.stderr
    assert list(tmp_path.iterdir()) == []  # no DIR.tmp, nothing


def test_an_unwritable_picture_leaves_no_plan_behind(tmp_path):
    proc = _mtusp(*BASE, "--out", "plan.json", "--plot", "/proc/plan.png", cwd=tmp_path)
    assert proc.returncode == 2
    assert "--plot" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_plan_picture_and_log_all_written(tmp_path):
    proc = _mtusp(*BASE, "--out", "plan.json", "--plot", "plan.png", "--log", "plan.mcap", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json", "plan.mcap", "plan.png"]


def test_a_range_beyond_the_map_is_walls_only_sight(tmp_path):
    proc = _mtusp(*BASE[:3], "1e200", *BASE[4:], "--out", "plan.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "plan.json").read_text())
    assert data["sensor_range"] is None and data["verification"]["ok"]


def test_vehicle_flags_make_the_vehicle_block(tmp_path):
    proc = _mtusp(*BASE, "--out", "plan.json", "--steering", "car", "--turn-radius", "0.6", "--speed", "0.8",
                  "--clearance", "0.1", "--robot-radius", "0.2", cwd=tmp_path)
    data = json.loads((tmp_path / "plan.json").read_text())
    assert data["vehicle"] == {"steering": "car", "robot_radius_m": 0.2, "clearance_m": 0.1, "turn_radius_m": 0.6,
                               "speed_m_s": 0.8, "view_margin_m": 0.25}   # the waypoint radius the upload sets
    driven = data["verification"]["driven"]
    assert driven["vehicle"]["steering"] == "car"
    assert proc.returncode == (0 if data["verification"]["ok"] else 1), proc.stderr


def test_the_view_margin_makes_every_cell_seen_within_the_range_less_the_margin(tmp_path):
    """With the default margin (the waypoint radius the upload sets, 0.25 m here) every cell is seen
    from the waypoints within 7.75 m of a range of 8 m, so a rover that takes a waypoint as reached
    0.25 m off still has it in range (sight past a corner can still differ: see the README's Limits);
    --view-margin 0 plans for the exact points, as the paper's problem, and its vehicle block says
    nothing of a margin."""
    import numpy as np

    import mtusp
    from mtusp.grid import reachable_from_points

    proc = _mtusp(*BASE, "--out", "robust.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    exact = _mtusp(*BASE, "--out", "exact.json", "--view-margin", "0", cwd=tmp_path)
    assert exact.returncode == 0, exact.stderr
    robust = json.loads((tmp_path / "robust.json").read_text())
    assert robust["vehicle"]["view_margin_m"] == 0.25 and robust["sensor_range"] == 8.0
    assert "view_margin_m" not in json.loads((tmp_path / "exact.json").read_text())["vehicle"]
    area = mtusp.read_map(mtusp.bundled_map(BASE[1]))
    target = reachable_from_points(area, [(0.5, 0.5)])
    pts = np.vstack([np.asarray(v["waypoints"], float) for v in robust["vehicles"]])
    assert not (target & ~mtusp.seen_mask(area, pts, 7.75)).any()


@pytest.mark.parametrize("args, message", [
    (["--steering", "car"], "--steering car needs --turn-radius"),
    (["--speed", "0"], "--speed"),
    (["--clearance", "-1"], "--clearance"),
    (["--steering", "tank"], "invalid choice"),
    (["--view-margin", "-1"], "--view-margin"),
    (["--view-margin", "8"], "--view-margin 8 must be less than --range 8"),
])
def test_bad_vehicle_flags_are_one_line_errors(tmp_path, args, message):
    proc = _mtusp(*BASE, "--out", "plan.json", *args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert not (tmp_path / "plan.json").exists()


def test_a_start_on_the_edge_of_an_obstacle_is_bad_input_not_an_invalid_plan(tmp_path):
    proc = _mtusp("plan", "random-32-32-10", "--range", "8", "--start", "7.0,31.0", "--seconds", "2",
                  "--out", "p.json", cwd=tmp_path)
    assert proc.returncode == 2 and "touches an obstacle" in proc.stderr, proc.stderr
    assert not (tmp_path / "p.json").exists()


@pytest.mark.parametrize("option, target", [("--out", "/sys/x"), ("--plot", "/sys/x.png"), ("--log", "/sys/x.mcap"),
                                            ("--out", "/proc/x.json")])
def test_an_output_in_a_directory_that_takes_no_files_fails_before_planning(tmp_path, option, target):
    """Root passes every permission check, yet /sys and /proc take no new file: the output is tried
    before the map is read, not after the planning budget (--seconds 60 here)."""
    import time

    args = ["plan", "random-32-32-10", "--range", "8", "--start", "0.5,0.5", "--seconds", "60"]
    outs = {"--out": "plan.json", option: target}
    t0 = time.monotonic()
    proc = _mtusp(*args, *[x for kv in outs.items() for x in kv], cwd=tmp_path)
    elapsed = time.monotonic() - t0
    assert proc.returncode == 2, proc.stderr
    assert option in proc.stderr and "cannot write" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert "map random-32-32-10" not in proc.stdout + proc.stderr and elapsed < 50
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name, ok", [("x.txt", False), ("x", False), ("x.jpg", False), ("x.svg", True),
                                      ("x.pdf", True)])
def test_the_picture_format_is_the_suffix_s_or_refused(tmp_path, name, ok):
    args = ["plan", "random-32-32-10", "--range", "8", "--start", "0.5,0.5", "--seconds", "60", "--iterations", "20",
            "--quiet"]  # ends after 20 iterations: a loaded machine's slow start does not eat the budget
    proc = _mtusp(*args, "--out", "plan.json", "--plot", name, cwd=tmp_path)
    if not ok:
        assert proc.returncode == 2 and "--plot" in proc.stderr and ".png, .pdf, .svg" in proc.stderr, proc.stderr
        assert list(tmp_path.iterdir()) == []
        return
    assert proc.returncode == 0, proc.stderr
    head = (tmp_path / name).read_bytes()[:64]
    assert head.startswith(b"%PDF") if name.endswith(".pdf") else b"<svg" in (tmp_path / name).read_bytes()[:2000]

"""``mtusp plan`` as a user runs it: a real subprocess, real files."""

import json
import subprocess
import sys

import pytest


def _mtusp(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mtusp", *args], capture_output=True, text=True, timeout=120,
                          cwd=cwd)


def test_plan_writes_a_verified_plan_and_a_picture(tmp_path):
    out, png = tmp_path / "plan.json", tmp_path / "plan.png"
    proc = _mtusp("plan", "random-32-32-10", "--range", "8", "--start", "0.5,0.5", "--start", "31.5,31.5",
                  "--seconds", "3", "--seed", "4", "--out", str(out), "--plot", str(png))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert [v["id"] for v in data["vehicles"]] == ["ugv1", "ugv2"]
    assert data["verification"]["ok"] and data["verification"]["coverage"] == 1.0
    assert data["stats"]["seed"] == 4 and data["sensor_range"] == 8.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "coverage 100.00%" in proc.stdout
    assert "first plan" in proc.stderr  # progress goes to stderr


def test_separation_is_planned_in_and_reported_for_rovers_parked_side_by_side(tmp_path):
    out = tmp_path / "plan.json"
    starts = [a for k in range(4) for a in ("--start", f"{1.5 + k},1.5")]   # 1 m apart, robot radius 0.3
    proc = _mtusp("plan", "empty-32-32", "--range", "8", *starts, "--robot-radius", "0.3", "--separation", "0.3",
                  "--seconds", "60", "--iterations", "100", "--seed", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = json.loads(out.read_text())
    assert data["separation_m"] == 0.3 and all("times_s" in v for v in data["vehicles"])
    sep = data["verification"]["separation"]
    assert sep["ok"] and sep["least_gap_window_m"] >= 0.3 and sep["tolerance"] == 0.2
    dec = data["stats"]["deconfliction"]
    assert dec["makespan_s_with"] >= dec["makespan_s_without"] > 0 and dec["least_gap_m"] >= 0.3
    assert data["objective"]["makespan_s"] == pytest.approx(dec["makespan_s_with"], abs=1e-3)
    line = proc.stdout.splitlines()[0]
    assert "separation 0.3 m kept (least gap " in line and ("holds" in line) and line.endswith(")")
    # --separation 0 still times and checks (bodies may not touch), and the flag's value is recorded
    proc0 = _mtusp("plan", "empty-32-32", "--range", "8", *starts, "--robot-radius", "0.3", "--separation", "0",
                   "--seconds", "60", "--iterations", "100", "--seed", "1", "--out", str(out))
    assert proc0.returncode == 0 and json.loads(out.read_text())["separation_m"] == 0.0


def test_plan_on_a_ros_map_with_inflation_and_coarse_cells(tmp_path):
    out = tmp_path / "plan.json"
    proc = _mtusp("plan", "turtlebot3_world", "--range", "inf", "--start", "-2.0,-0.5", "--robot-radius", "0.1",
                  "--cell", "0.1", "--seconds", "5", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert data["sensor_range"] is None and data["verification"]["ok"]
    assert data["stats"]["resolution"] == pytest.approx(0.1)


@pytest.mark.parametrize("args, message", [
    (["nothere.map", "--range", "5", "--start", "1,1"], "does not exist"),
    (["pyproject.toml", "--range", "5", "--start", "1,1"], "unknown map format"),
    (["random-32-32-10", "--range", "0", "--start", "1,1"], "must be positive"),
    (["random-32-32-10", "--range", "5", "--start", "99,1"], "outside the map"),
    (["random-32-32-10", "--range", "5", "--start", "1,1", "--alpha", "-0.1"], "alpha"),
    (["random-32-32-10", "--range", "5"], "required: --start"),
    (["random-32-32-10", "--range", "5", "--start", "one,two"], "not a point"),
    # flags that would do nothing are refused, not silently ignored
    (["random-32-32-10", "--range", "5", "--start", "1,1", "--turn-radius", "2"], "skid rover turns in place"),
    (["random-32-32-10", "--range", "5", "--start", "1,1", "--origin", "47,8"], "without --log"),
    (["random-32-32-10", "--range", "5", "--start", "1,1", "--bearing", "30"], "give --origin too"),
    (["random-32-32-10", "--range", "5", "--start", "1,1", "--separation", "-0.1"], "--separation: '-0.1' must be"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    out = tmp_path / "plan.json"
    proc = _mtusp("plan", *args, "--out", str(out), cwd=tmp_path.parent if "pyproject" not in args[0] else None)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert not out.exists()


def test_the_map_help_names_every_map_reader():
    from mtusp.maps import GENERATED_SPECS, READERS

    proc = _mtusp("plan", "--help")
    assert proc.returncode == 0, proc.stderr
    text = " ".join(proc.stdout.split())  # argparse wraps the help
    for reader in READERS:
        assert reader.description in text and reader.suffixes[0] in text, reader.name
    assert GENERATED_SPECS in text


def test_start_in_an_obstacle(tmp_path):
    (tmp_path / "w.map").write_text("type octile\nheight 2\nwidth 3\nmap\n.@.\n...\n")
    proc = _mtusp("plan", str(tmp_path / "w.map"), "--range", "3", "--start", "1.5,1.5", "--out",
                  str(tmp_path / "p.json"))
    assert proc.returncode == 2 and "lies in an obstacle" in proc.stderr


def test_plan_logs_to_mcap_with_the_map_when_given_an_origin(tmp_path):
    from mcap.reader import make_reader

    log = tmp_path / "plan.mcap"
    proc = _mtusp("plan", "random-32-32-10", "--range", "8", "--start", "0.5,0.5", "--seconds", "2",
                  "--out", str(tmp_path / "plan.json"), "--log", str(log), "--origin", "47.397742,8.545594,488")
    assert proc.returncode == 0, proc.stderr
    with log.open("rb") as f:
        topics = [ch.topic for _, ch, _ in make_reader(f).iter_messages()]
    assert sorted(topics) == ["/cover", "/map", "/plan", "/plan/geojson"]


def test_a_budget_used_up_before_planning_gives_the_least_plan_and_says_what_was_cut(tmp_path):
    """A machine too slow for --seconds (issue 26): the plan ready by the deadline (the first plan,
    no search) is written and verified, and the log says what was cut, instead of a refusal."""
    out = tmp_path / "plan.json"
    proc = _mtusp("plan", "random-32-32-10", "--range", "8", "--start", "0.5,0.5", "--start", "5.5,0.5",
                  "--seconds", "0.01", "--seed", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert data["verification"]["ok"] and data["stats"]["iterations"] == 0
    assert "was used up before planning began" in proc.stderr and "planning the least" in proc.stderr
    assert "budget cut:" in proc.stderr and "no search: the first plan is the plan" in proc.stderr, proc.stderr


def test_the_map_rules_of_the_one_check_in_the_flags_words(tmp_path):
    """A range past the map's diagonal is planned as unlimited (said, null in the plan); a car whose
    turning circle does not fit the map is one line and exit 2 (mtusp.params.PlanParams.fitted)."""
    out = tmp_path / "plan.json"
    proc = _mtusp("plan", "empty-32-32", "--range", "50", "--start", "1,1", "--iterations", "2", "--seed", "1",
                  "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["sensor_range"] is None
    assert "range 50 m reaches across the whole map (45.3 m)" in proc.stderr
    proc = _mtusp("plan", "empty-32-32", "--range", "5", "--start", "1,1", "--steering", "car", "--turn-radius", "20",
                  "--out", str(tmp_path / "car.json"))
    assert proc.returncode == 2 and not (tmp_path / "car.json").exists()
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "a car that turns on a 40 m circle cannot turn round in this 32 x 32 m map" in lines[0]

"""``mtusp demo``, ``mtusp run`` and ``mtusp bridge`` as a user runs them."""

import json
import re

from mtusp.app import main
from tests.app.scenarios import write_scenario


def test_demo_kills_a_rover_replans_and_writes_its_files(tmp_path, capsys):
    out = tmp_path / "demo"
    code = main(["demo", "--count", "2", "--kill", "ugv1", "--time-scale", "15", "--plan-seconds", "1",
                 "--replan-seconds", "0.3", "--out-dir", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "ugv1 LOST: liveliness" in text and "replanned v2: survivors ugv2" in text
    assert "coverage: 100.0%" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "complete" and summary["losses"][0]["vehicle"] == "ugv1"
    assert [p["reason"] for p in summary["plans"]] == ["initial", "dropout"]
    # the least body gap, measured from the run's own MCAP log at the end
    sep = summary["separation_log"]
    assert sep["vehicles"] == ["ugv1", "ugv2"] and sep["robot_radius_m"] > 0 and sep["separation_m"] >= 0
    assert summary["least_body_gap_m"] == sep["least_gap_m"] == sep["pairs"][0]["least_gap_m"]
    printed = re.search(r"least body gap: (-?[0-9.]+) m \(ugv1-ugv2 at \+", text)
    assert printed and abs(float(printed.group(1)) - summary["least_body_gap_m"]) <= 0.005, text  # .2f of 3 decimals
    assert (out / "paths.png").stat().st_size > 10_000
    assert (out / "run.mcap").stat().st_size > 10_000
    plans = json.loads((out / "plans.json").read_text())
    assert [v["id"] for v in plans[1]["plan"]["vehicles"]] == ["ugv2"]


def test_run_a_scenario_with_mock_rovers_started_apart(tmp_path, capsys):
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.geodesy import GeoFrame

    frame = GeoFrame(47.397742, 8.545594, 488.0)
    specs = []
    for i, x in enumerate((0.5, 5.5)):
        lat, lon, alt = frame.to_wgs84(x, 0.5)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, time_scale=10.0))
    with MockFleet.spawn(specs) as fleet:
        sc = write_scenario(tmp_path / "s.toml", fleet.rovers)
        code = main(["run", str(sc), "--out-dir", str(tmp_path / "out"), "--no-mcap"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "r1 holds plan v1" in text and "r2 holds plan v1" in text
    assert "outcome: complete" in text
    assert not (tmp_path / "out" / "run.mcap").exists()
    assert "least body gap: " not in text and "from the MCAP log" not in text   # no log, nothing measured
    assert "least_body_gap_m" not in json.loads((tmp_path / "out" / "summary.json").read_text())


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('map = "empty-32-32"\n')
    assert main(["run", str(bad)]) == 2
    assert "mtusp run: error: scenario: [origin]" in capsys.readouterr().err
    assert main(["demo", "--kill", "ugv9", "--out-dir", str(tmp_path / "d")]) == 2
    assert "kill 'ugv9' is not one of" in capsys.readouterr().err
    assert main(["bridge", "--vehicle", "a", "--url", "bogus", "--origin", "47,8"]) == 2
    assert "MAVLink URL 'bogus'" in capsys.readouterr().err


def _killed_run_log(path):
    """What a SIGKILLed run leaves: a run log cut before its footer."""
    from mission_io.mcaplog import RunLog

    with RunLog(path, chunk_size=512, flush_interval_s=60.0) as log:
        for i in range(50):
            log.status("r1", {"i": i})
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])
    return data[: len(data) * 2 // 3]


def test_a_restarted_run_keeps_the_unfinished_log_of_the_crashed_one(tmp_path, capsys):
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.geodesy import GeoFrame
    from mission_io.mcaplog import check_log

    out = tmp_path / "out"
    out.mkdir()
    crashed = _killed_run_log(out / "run.mcap")
    frame = GeoFrame(47.397742, 8.545594, 488.0)
    lat, lon, alt = frame.to_wgs84(0.5, 0.5)
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                                    time_scale=10.0)]) as fleet:
        sc = write_scenario(tmp_path / "s.toml", fleet.rovers)
        code = main(["run", str(sc), "--out-dir", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.out + captured.err
    kept = sorted(out.glob("run-unfinished-*.mcap"))
    assert len(kept) == 1 and kept[0].read_bytes() == crashed
    warning = [line for line in captured.err.splitlines() if line.startswith("warning:")]
    assert len(warning) == 1 and str(kept[0]) in warning[0] and "mtusp log recover" in warning[0], captured.err
    assert check_log(out / "run.mcap") is None  # the new run's log, whole


def test_output_directories_that_take_no_files_fail_before_anything_starts(tmp_path, capsys):
    assert main(["demo", "--out-dir", "/sys/mtusp-demo"]) == 2
    captured = capsys.readouterr()
    assert "--out-dir '/sys/mtusp-demo'" in captured.err and "cannot write" in captured.err
    assert "demo:" not in captured.out  # no rover was started
    from types import SimpleNamespace

    sc = write_scenario(tmp_path / "s.toml", [SimpleNamespace(url="udpout:127.0.0.1:9", sysid=1)])
    assert main(["run", sc, "--out-dir", "/proc/mtusp-run/out"]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert main(["export", "tests/data/mission_plan_small.json", "--origin", "47.397742,8.545594,488",
                 "--format", "qgc", "--out-dir", "/sys/mtusp-export"]) == 2
    assert "--out-dir '/sys/mtusp-export'" in capsys.readouterr().err


def test_run_a_scenario_whose_rover_is_on_a_serial_line(tmp_path, capsys):
    """The scenario's url is the rover's serial device (a pseudo-terminal here): bridge, upload, drive."""
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.geodesy import GeoFrame

    lat, lon, alt = GeoFrame(47.397742, 8.545594, 488.0).to_wgs84(0.5, 0.5)
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, time_scale=10.0)],
                         transport="serial") as fleet:
        assert fleet.rovers[0].url.startswith("/dev/")
        sc = write_scenario(tmp_path / "s.toml", fleet.rovers)
        code = main(["run", str(sc), "--out-dir", str(tmp_path / "out"), "--no-mcap"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "r1 holds plan v1" in text and "outcome: complete" in text


def test_the_demo_plans_for_its_bodies_and_its_rovers_collide_unless_told_not_to():
    from mtusp.app import build_parser
    from mtusp.app.demo import DemoSettings

    parser = build_parser()
    assert parser.parse_args(["demo"]).contact is True
    assert parser.parse_args(["demo", "--contact"]).contact is True
    assert parser.parse_args(["demo", "--no-contact"]).contact is False
    from mtusp.app.demo import demo_inputs

    from fleet.mock import RoverSpec

    s = DemoSettings()
    assert s.robot_radius_m == 0.3 and s.separation_m == 0.3   # the mock rovers' 0.3 m discs
    assert RoverSpec(sysid=1, home_lat_deg=0.0, home_lon_deg=0.0).robot_radius_m == s.robot_radius_m
    # what the demo plans and spawns with them (radii other than the mock's default, so they are passed on)
    _, _, specs, config = demo_inputs(DemoSettings(robot_radius_m=0.4, separation_m=0.5))
    assert [spec.robot_radius_m for spec in specs] == [0.4] * s.count
    assert config.vehicle_model.robot_radius_m == 0.4 and config.separation_m == 0.5
    assert config.separation.separation_m == 0.5 and config.separation.enabled
    assert not demo_inputs(DemoSettings(live_separation=False))[3].separation.enabled

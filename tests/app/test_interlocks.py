"""Before any rover moves: where it stands is checked against the plan's start and the plan's map.

Real mock rovers over UDP, the real ``mtusp`` dispatcher, the missions read back with pymavlink.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

import fleet.mock as mock
from mission_io.geodesy import GeoFrame
from mission_io.link import MavLink
from mission_io.protocol import download_mission
from mtusp.app import main
from mtusp.maps import from_array
from mtusp.visibility import segment_free
from tests.app.scenarios import write_scenario

ORIGIN = "47.397742,8.545594,488"
FRAME = GeoFrame(47.397742, 8.545594, 488.0, 90.0)


def _walled_map(tmp_path) -> tuple[str, object]:
    """20 x 20 cells of 1 m, a wall across y 9..10 from x 0 to 15 (row 0 is north), as a .npy map."""
    free = np.ones((20, 20), dtype=bool)
    free[10, :15] = False
    path = tmp_path / "walled.npy"
    np.save(path, free)
    return str(path), from_array(free, 1.0)


def _plan(tmp_path, waypoints) -> str:
    length = sum(math.dist(a, b) for a, b in zip(waypoints, waypoints[1:]))
    plan = {"vehicles": [{"id": "ugv1", "waypoints": waypoints, "surveillance": [1]}], "sensor_range": 10.0,
            "alpha": 1.0, "objective": {"makespan": length, "total": length},
            "stats": {"sets": 1, "seconds": 0.0, "iterations": 0, "seed": 1, "grid": [20, 20], "resolution": 1.0}}
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))
    return str(path)


def _rover_at(x_m: float, y_m: float, **kw) -> mock.RoverSpec:
    lat, lon, _ = FRAME.to_wgs84(x_m, y_m)
    return mock.RoverSpec(sysid=1, home_lat_deg=float(lat), home_lon_deg=float(lon), upload_item_interval_ms=1, **kw)


def _held(url: str):
    with MavLink(url) as link:
        return download_mission(link, 1, timeout_s=0.5)


def _params(url: str, *names) -> dict:
    from mission_io.params import VehicleParams

    with MavLink(url) as link:
        link.wait_heartbeat(1, 5.0)
        return {n: v.value for n, v in VehicleParams(link, 1).read_many(list(names)).items()}


def test_a_rover_far_from_its_start_is_refused_by_upload_start_and_nothing_changes(tmp_path, capsys):
    plan = _plan(tmp_path, [[2.5, 2.5], [17.5, 2.5], [17.5, 5.5]])
    with mock.MockFleet.spawn([_rover_at(2.5, 32.5)]) as fl:  # 30 m north of its start
        url = fl.rovers[0].url
        before = _params(url, "WP_SPEED", "WP_RADIUS")
        rc = main(["upload", plan, "--origin", ORIGIN, "--vehicle", f"ugv1={url}", "--start"])
        err = capsys.readouterr().err
        assert rc == 1
        # the tolerance: two waypoint radii, or the GPS error (twice the h_acc the mock reports as SITL does)
        assert re.fullmatch(r"mtusp upload: ugv1 stands 30\.0 m from its plan's start \(tolerance (\d\.\d\d) m: "
                            r"max\(2 x waypoint radius 0\.25 m, GPS error (\d\.\d\d) m\)\); not started: drive it "
                            r"there, or give --approach --map MAP", err.splitlines()[0]), err
        assert len(_held(url).items) <= 1  # no mission (ArduPilot's home at most)
        assert _params(url, "WP_SPEED", "WP_RADIUS") == before  # nothing was set on it
        # within a tolerance given by hand it goes
        rc = main(["upload", plan, "--origin", ORIGIN, "--vehicle", f"ugv1={url}", "--start",
                   "--start-tolerance", "31"])
        out = capsys.readouterr().out
        assert rc == 0 and "ugv1: at its start (30.00 m off, tolerance 31.00 m)" in out


def test_approach_goes_round_the_wall_from_where_the_rover_stands(tmp_path, capsys):
    map_path, area = _walled_map(tmp_path)
    plan = _plan(tmp_path, [[2.5, 2.5], [12.5, 2.5], [12.5, 5.5]])
    with mock.MockFleet.spawn([_rover_at(2.5, 17.5)]) as fl:  # behind the wall, 15 m from the start
        url = fl.rovers[0].url
        rc = main(["upload", plan, "--origin", ORIGIN, "--vehicle", f"ugv1={url}", "--approach",
                   "--map", map_path])
        out = capsys.readouterr().out
        assert rc == 0, out
        assert "ugv1 stands 15.0 m from its plan's start" in out and "an approach of" in out
        held = _held(url)
    nav = [i for i in held.items[1:] if i.command == 16]
    lat = np.array([i.x for i in nav]) * 1e-7
    lon = np.array([i.y for i in nav]) * 1e-7
    x, y = FRAME.from_wgs84(lat, lon)
    pts = np.column_stack([x, y])
    assert np.allclose(pts[0], (2.5, 17.5), atol=0.05)  # from where it stands
    assert np.allclose(pts[-3:], [(2.5, 2.5), (12.5, 2.5), (12.5, 5.5)], atol=0.05)  # then its plan
    assert all(segment_free(area, p, q) for p, q in zip(pts, pts[1:])), pts
    assert pts[:, 0].max() >= 15.0  # round the wall's end


@pytest.mark.parametrize("where, words", [((-1097.5, 2.5), "outside the map (at (-1097.5, 2.5) m, 1097.5 m beyond"),
                                          ((5.5, 9.5), "on an obstacle (at (5.50, 9.50) m")])
def test_upload_with_the_map_refuses_a_rover_outside_it_or_on_an_obstacle(tmp_path, capsys, where, words):
    map_path, _ = _walled_map(tmp_path)
    plan = _plan(tmp_path, [[2.5, 2.5], [12.5, 2.5]])
    with mock.MockFleet.spawn([_rover_at(*where)]) as fl:
        url = fl.rovers[0].url
        rc = main(["upload", plan, "--origin", ORIGIN, "--vehicle", f"ugv1={url}", "--map", map_path])
        err = capsys.readouterr().err
        assert rc == 1 and err.startswith(f"mtusp upload: ugv1 stands {words}") and "it gets no mission" in err
        assert len(_held(url).items) <= 1


def test_no_start_without_a_valid_fix(tmp_path, capsys):
    plan = _plan(tmp_path, [[2.5, 2.5], [12.5, 2.5]])
    with mock.MockFleet.spawn([_rover_at(2.5, 2.5, ekf_ready_s=600.0)]) as fl:
        rc = main(["upload", plan, "--origin", ORIGIN, "--vehicle", f"ugv1={fl.rovers[0].url}", "--start",
                   "--heartbeat-timeout", "2"])
    err = capsys.readouterr().err
    assert rc == 1 and "ugv1: no valid position (GPS no fix (fix type 1; 3 or more needed))" in err


@pytest.mark.parametrize("argv, message", [(["--approach"], "--approach plans the approach on the plan's map"),
                                           (["--cell", "2"], "--resolution and --cell describe the plan's map"),
                                           (["--map", "empty-32-32"], "--map empty-32-32 is 32 x 32 cells")])
def test_approach_and_map_input_errors_are_one_line_exit_2(tmp_path, capsys, argv, message):
    plan = _plan(tmp_path, [[2.5, 2.5], [12.5, 2.5]])
    rc = main(["upload", plan, "--origin", ORIGIN, "--vehicle", "ugv1=udpout:127.0.0.1:9"] + argv)
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and message in err, err


def test_run_refuses_a_rover_outside_the_map_and_sends_nobody_off(tmp_path, capsys):
    frame = GeoFrame(47.397742, 8.545594, 488.0)
    lat, lon, alt = frame.to_wgs84(-1100.0, 0.5)  # 1.1 km west of the map
    spec = mock.RoverSpec(sysid=1, home_lat_deg=float(lat), home_lon_deg=float(lon), home_alt_m=float(alt),
                          time_scale=10.0)
    with mock.MockFleet.spawn([spec]) as fl:
        r = fl.rovers[0]
        sc = write_scenario(tmp_path / "s.toml", [r], ids=["ugv1"])
        rc = main(["run", str(sc), "--out-dir", str(tmp_path / "out"), "--no-mcap"])
        captured = capsys.readouterr()
        assert rc == 1, captured.out
        assert "holds plan" not in captured.out
        assert captured.err.startswith("mtusp run: refused to start: ugv1 stands outside the map (at (-1100.0, 0.5) m")
        assert len(_held(r.url).items) <= 1


@pytest.mark.parametrize("argv, message", [
    (["plan", "empty-32-32", "--range", "8", "--start", "1.5,1.5", "--speed", "1e6", "--out", "{tmp}/p.json"],
     "--speed = 1e+06 m/s is above the 10 m/s a ground rover is allowed"),
    (["plan", "empty-32-32", "--range", "8", "--start", "1.5,1.5", "--speed", "3", "--max-speed", "2",
      "--out", "{tmp}/p.json"], "--speed = 3 m/s is above the 2 m/s"),
    (["plan", "empty-32-32", "--range", "8", "--start", "1.5,1.5", "--steering", "car", "--turn-radius", "1",
      "--speed", "5", "--out", "{tmp}/p.json"], "needs 2.55 g of lateral acceleration"),
    (["export", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--bearing", "400", "--format", "qgc",
      "--out-dir", "{tmp}"], "bearing 400 is outside [-360, 360]"),
    (["export", "tests/data/mission_plan_small.json", "--origin", "47.39,8.54,1e12", "--format", "qgc",
      "--out-dir", "{tmp}"], "altitude 1e+12 m is outside [-500, 9000] m"),
    (["upload", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--speed", "1e6",
      "--vehicle", "ugv1=udpout:127.0.0.1:9"], "--speed = 1e+06 m/s is above the 10 m/s"),
])
def test_limits_are_refused_in_one_line_before_any_work(tmp_path, capsys, argv, message):
    rc = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and message in err, err
    assert not list(tmp_path.iterdir())


def test_upload_refuses_a_plan_faster_than_the_vehicle_says_it_drives(tmp_path, capsys):
    # the mock, as Rover: CRUISE_SPEED 2 m/s at CRUISE_THROTTLE 50 %: 4 m/s at full throttle
    plan = json.loads(open("tests/data/mission_plan_small.json").read())
    plan["vehicles"] = plan["vehicles"][:1]
    plan["objective"] = {"makespan": 300.0, "total": 300.0}
    plan["vehicle"] = {"steering": "skid", "speed_m_s": 5.0}
    path = tmp_path / "fast.json"
    path.write_text(json.dumps(plan))
    with mock.MockFleet.spawn([_rover_at(0.0, 0.0)]) as fl:
        url = fl.rovers[0].url
        before = _params(url, "WP_SPEED", "WP_RADIUS")
        rc = main(["upload", str(path), "--origin", ORIGIN, "--vehicle", f"ugv1={url}"])
        err = capsys.readouterr().err
        assert rc == 1
        assert err.splitlines()[0] == ("mtusp upload: vehicle ugv1 cannot drive the plan's 5 m/s (CRUISE_SPEED 2 m/s "
                                       "at CRUISE_THROTTLE 50 %: 4.00 m/s at full throttle); plan slower (--speed) "
                                       "or calibrate its throttle")
        assert _params(url, "WP_SPEED", "WP_RADIUS") == before
        assert not (tmp_path / "params-ugv1.json").exists()


def _two_rovers_apart():
    frame = GeoFrame(47.397742, 8.545594, 488.0)
    specs = []
    for i, x in enumerate((0.5, 5.5)):
        lat, lon, alt = frame.to_wgs84(x, 0.5)
        specs.append(mock.RoverSpec(sysid=i + 1, home_lat_deg=float(lat), home_lon_deg=float(lon),
                                    home_alt_m=float(alt), time_scale=20.0))
    return specs


@pytest.mark.parametrize("allow", [False, True], ids=["refused", "allow-missing"])
def test_a_vehicle_with_a_wrong_sysid_is_diagnosed_and_the_run_does_not_claim_success(tmp_path, capsys, allow):
    with mock.MockFleet.spawn(_two_rovers_apart()) as fl:
        r1, r2 = fl.rovers
        sc = write_scenario(tmp_path / "s.toml", fl.rovers, sysids=[1, 7], extra_planner="startup_timeout_s = 12.0")
        out = tmp_path / "out"
        rc = main(["run", sc, "--out-dir", str(out), "--no-mcap"] + (["--allow-missing"] if allow else []))
        text = capsys.readouterr().out
    why = f"no MAVLink heartbeat from system 7 at {r2.url}, but from system 2: a wrong sysid in the scenario?"
    assert f"r2 ({why})" in text  # while waiting, the diagnosis already
    summary = json.loads((out / "summary.json").read_text())
    assert summary["missing"] == [{"vehicle": "r2", "why": why}]
    assert f"missing: r2 never came up: {why}" in text
    assert f"no MAVLink heartbeat from system 7 on {r2.url} yet; heard system(s) 2 instead" in \
        (out / "bridge-r2.log").read_text()  # the bridge's own log says so too
    if not allow:
        assert rc == 1, text
        assert "holds plan" not in text  # no rover was started
        assert summary["outcome"] == "incomplete"
        assert f"outcome: incomplete: r2 never came up ({why}); no rover was started (--allow-missing" in text
    else:
        assert rc == 0, text
        assert "r1 holds plan v1" in text and "r2 holds" not in text
        assert summary["outcome"] == "complete"
        assert "planned without r2 (--allow-missing): r2 never came up" in summary["message"]


def test_an_upload_leaving_plan_vehicles_without_a_rover_is_refused_unless_only_names_them(tmp_path, capsys):
    plan = "tests/data/mission_plan_small.json"  # ugv1 and ugv2
    with mock.MockFleet.spawn([_rover_at(0.0, 0.0)]) as fl:
        url = fl.rovers[0].url
        rc = main(["upload", plan, "--origin", ORIGIN, "--vehicle", f"ugv1={url}", "--params-dir", str(tmp_path)])
        err = capsys.readouterr().err
        assert rc == 2 and err == ("mtusp upload: error: the plan's ugv2 has no --vehicle: their share of the area "
                                   "would never be seen; give each a --vehicle, or --only ugv1 to upload only those\n")
        assert len(_held(url).items) <= 1  # refused before any traffic
        rc = main(["upload", plan, "--origin", ORIGIN, "--vehicle", f"ugv1={url}", "--only", "ugv2"])
        assert rc == 2 and "--only names ugv2 but --vehicle gives ugv1" in capsys.readouterr().err
        rc = main(["upload", plan, "--origin", ORIGIN, "--vehicle", f"ugv1={url}", "--only", "ugv1",
                   "--params-dir", str(tmp_path)])
        out = capsys.readouterr().out
        assert rc == 0 and "not uploaded (--only ugv1): ugv2" in out

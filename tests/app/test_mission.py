"""mtusp export / upload, in-process through the real dispatcher (download: test_download.py; mtusp.app.mission)."""

from __future__ import annotations

import json
import time

import pytest

from mission_io.convert import plan_to_missions
from mtusp.document import Plan
from mission_io.geodesy import GeoFrame
from mission_io.qgc_plan import read_qgc_plan
from mtusp.app import main

ORIGIN = "47.397742,8.545594,488"
FRAME = GeoFrame(47.397742, 8.545594, 488.0, 30.0)


def test_export_writes_one_file_per_vehicle(tmp_path, capsys):
    rc = main(["export", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--bearing", "30",
               "--format", "wpl", "--out-dir", str(tmp_path / "out"), "--speed", "1.5", "--dwell", "4"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "ugv1: 6 items (4 waypoints, ardupilot)" in out and "ugv2: 5 items" in out
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["ugv1.waypoints", "ugv2.waypoints"]
    assert (tmp_path / "out" / "ugv1.waypoints").read_text().startswith("QGC WPL 110\n")


def test_export_errors_are_one_line_exit_2(tmp_path, capsys):
    rc = main(["export", "tests/data/mission_plan_small.json", "--origin", "95,8", "--format", "qgc",
               "--out-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "mtusp export: error:" in err and "latitude 95 is outside" in err


def test_a_planner_plan_exported_and_read_by_mavsdk_gives_our_lat_lon_sequence(tmp_path, capsys, mavsdk_gcs):
    flavour, gcs = mavsdk_gcs
    plan_path = tmp_path / "plan.json"
    rc = main(["plan", "empty-32-32", "--range", "8", "--start", "1.5,1.5", "--start", "30.5,30.5",
               "--seconds", "5", "--iterations", "30", "--seed", "1", "--out", str(plan_path), "--quiet"])
    assert rc == 0, capsys.readouterr().err
    plan = json.loads(plan_path.read_text())
    rc = main(["export", str(plan_path), "--origin", ORIGIN, "--bearing", "30", "--format", "qgc",
               "--flavour", flavour, "--dwell", "2", "--out-dir", str(tmp_path / "qgc")])
    assert rc == 0
    ours = plan_to_missions(Plan.from_json(plan), FRAME, flavour, dwell_s=2.0)
    assert len(ours) == 2
    for vehicle in plan["vehicles"]:
        vid = vehicle["id"]
        imported = gcs.mission_raw.import_qgroundcontrol_mission(str(tmp_path / "qgc" / f"{vid}.plan")).mission_items
        nav = [(i.x, i.y) for i in imported if i.command == 16 and i.frame in (3, 6)]
        assert nav == [(i.x, i.y) for i in ours[vid].items if i.command == 16 and i.frame == 6]
        # and those are the plan's waypoints, in order, to 1e-7 degrees
        lat, lon, _ = FRAME.to_wgs84([p[0] for p in vehicle["waypoints"]], [p[1] for p in vehicle["waypoints"]])
        assert [x for x, _ in nav] == [round(v * 1e7) for v in lat]
        assert [y for _, y in nav] == [round(v * 1e7) for v in lon]
        holds = [i.param1 for i in imported if i.command == 16 and i.frame in (3, 6)]
        assert [k for k, h in enumerate(holds) if h > 0] == sorted(vehicle["surveillance"])


def test_upload_reports_each_vehicle_and_exits_1_naming_the_one_that_failed(tmp_path, capsys):
    import fleet.mock as mock
    specs = [mock.RoverSpec(sysid=1, home_lat_deg=47.3977, home_lon_deg=8.5456),
             mock.RoverSpec(sysid=2, home_lat_deg=47.3977, home_lon_deg=8.5456, flavour="px4",
                            refuse_next_upload=True)]
    with mock.MockFleet.spawn(specs) as fleet:
        r1, r2 = fleet.rovers
        rc = main(["upload", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--bearing", "30",
                   "--vehicle", f"ugv1={r1.url}", "--vehicle", f"ugv2={r2.url}", "--timeout", "0.3",
                   "--params-dir", str(tmp_path)])
        captured = capsys.readouterr()
        assert rc == 1
        assert "ugv1: upload 5/5" in captured.out and "ugv1 (system 1): 5 items uploaded, verified" in captured.out
        assert "ugv2 (system 2): upload failed: MAV_MISSION_DENIED" in captured.err
        assert "1 of 2 vehicle(s) did not take their mission: ugv2" in captured.err

        out = tmp_path / "ugv1.plan"
        rc = main(["download", "--vehicle", f"ugv1={r1.url}", "--out", str(out), "--timeout", "0.3"])
        assert rc == 0 and "ugv1 (system 1): 5 items (ardupilot)" in capsys.readouterr().out
        back = read_qgc_plan(out)
        expected = plan_to_missions(Plan.from_json(json.loads(open("tests/data/mission_plan_small.json").read())), FRAME)["ugv1"]
        assert back.positions_deg() == expected.positions_deg()

        # the second time the PX4 rover takes it, re-encoded without a home item, and starts
        rc = main(["upload", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--bearing", "30",
                   "--vehicle", f"ugv2={r2.url}", "--timeout", "0.3", "--start", "--params-dir", str(tmp_path),
                   "--only", "ugv2",
                   "--start-tolerance", "30"])  # the rover stands 18.8 m from its start (tests/app/test_interlocks.py)
        captured = capsys.readouterr()
        assert rc == 0, captured.err
        assert "ugv2 (system 2): 3 items uploaded, verified, started" in captured.out
        assert "not uploaded (--only ugv2): ugv1" in captured.out
        from mission_io.link import MavLink

        with MavLink(r2.url) as link:
            hb = link.wait_heartbeat(2, 5.0)
            deadline = time.monotonic() + 3.0
            while not hb.armed and time.monotonic() < deadline:
                time.sleep(0.05)
                hb = link.heartbeat(2)
            assert hb.armed and hb.custom_mode == (4 << 16) | (4 << 24)  # PX4 AUTO.MISSION


@pytest.mark.parametrize("argv, message", [
    (["--vehicle", "ugv1"], "is not ID=URL"),
    (["--vehicle", "ugv1=http://127.0.0.1:9"], "is not udpout:HOST:PORT"),
    (["--vehicle", "ugv1=serial:ttyS0"], "expected a device path such as /dev/ttyUSB0"),
    (["--vehicle", "ugv1=/dev/ttyUSB0:12345"], "baud rate 12345 is not one of"),
    (["--vehicle", "ugv9=udpout:127.0.0.1:9"], "no mission in the plan for vehicle(s) ugv9"),
    (["--vehicle", "ugv1=udpout:127.0.0.1:9", "--vehicle", "ugv2=udpout:127.0.0.1:9"], "#SYSID"),
])
def test_upload_input_errors_exit_2(argv, message, capsys):
    rc = main(["upload", "tests/data/mission_plan_small.json", "--origin", ORIGIN] + argv)
    err = capsys.readouterr().err
    assert rc == 2 and message in err and err.startswith("mtusp upload: error:")


def _refused_tcp_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # closed again: connecting is refused


def _silent_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("url", [f"tcp:127.0.0.1:{_refused_tcp_port()}", f"udpout:127.0.0.1:{_silent_udp_port()}"],
                         ids=["tcp-refused", "udp-silent"])  # fixed ids: each xdist worker picks its own ports
def test_a_vehicle_not_reached_is_exit_1_for_upload_and_download_alike(url, tmp_path, capsys):
    """A refused TCP connection and a silent UDP peer are the same fault for the user: not reached."""
    rc = main(["upload", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--only", "ugv1", "--vehicle", f"ugv1={url}",
               "--heartbeat-timeout", "0.5", "--timeout", "0.2"])
    err = capsys.readouterr().err
    assert rc == 1 and "ugv1" in err and "not reached" in err, err
    rc = main(["download", "--vehicle", f"ugv1={url}", "--out", str(tmp_path / "m.plan"),
               "--heartbeat-timeout", "0.5", "--timeout", "0.2"])
    err = capsys.readouterr().err
    assert rc == 1 and "not reached" in err and "upload" not in err, err
    assert not (tmp_path / "m.plan").exists()


def _pymavlink_download(device: str, sysid: int) -> list:
    """The mission on the rover at ``device``, read by pymavlink alone (MISSION_REQUEST_INT)."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(device, baud=57600, source_system=246, dialect="ardupilotmega")
    try:
        conn.mav.heartbeat_send(6, 8, 0, 0, 0)
        conn.mav.mission_request_list_send(sysid, 1, 0)
        count = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=5)
        assert count is not None, "no MISSION_COUNT over the serial line"
        items = []
        for seq in range(count.count):
            conn.mav.mission_request_int_send(sysid, 1, seq, 0)
            item = None
            while item is None or item.seq != seq:
                item = conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=5)
                assert item is not None, f"no item {seq}"
            items.append(item)
        conn.mav.mission_ack_send(sysid, 1, 0, 0)
        return items
    finally:
        conn.close()


@pytest.mark.parametrize("spell", ["{dev}", "serial:{dev}:57600", "serial://{dev}:57600"],
                         ids=["bare-device", "serial-colon", "mavsdk"])
def test_upload_and_download_over_serial_lines(spell, tmp_path, capsys):
    """Two mock rovers on pseudo-terminals (what a telemetry radio or a USB cable looks like):
    mtusp upload in each spelling, read back through pymavlink, mtusp download."""
    import fleet.mock as mock

    specs = [mock.RoverSpec(sysid=1, home_lat_deg=47.3977, home_lon_deg=8.5456),
             mock.RoverSpec(sysid=2, home_lat_deg=47.3977, home_lon_deg=8.5456)]
    plan_path = "tests/data/mission_plan_small.json"
    with mock.MockFleet.spawn(specs, transport="serial") as fleet:
        r1, r2 = fleet.rovers
        rc = main(["upload", plan_path, "--origin", ORIGIN, "--bearing", "30",
                   "--vehicle", "ugv1=" + spell.format(dev=r1.device), "--vehicle", "ugv2=" + spell.format(dev=r2.device),
                   "--params-dir", str(tmp_path)])
        captured = capsys.readouterr()
        assert rc == 0, captured.err
        assert "ugv1 (system 1): 5 items uploaded, verified" in captured.out
        assert "ugv2 (system 2): 4 items uploaded, verified" in captured.out
        expected = plan_to_missions(Plan.from_json(json.loads(open(plan_path).read())), FRAME)["ugv2"]
        back = _pymavlink_download(r2.device, 2)
        assert [(i.x, i.y) for i in back[1:]] == [(i.x, i.y) for i in expected.items[1:]]
        out = tmp_path / "ugv1.plan"
        rc = main(["download", "--vehicle", "ugv1=" + spell.format(dev=r1.device), "--out", str(out)])
        assert rc == 0 and "ugv1 (system 1): 5 items (ardupilot)" in capsys.readouterr().out
        assert read_qgc_plan(out).positions_deg() == plan_to_missions(
            Plan.from_json(json.loads(open(plan_path).read())), FRAME)["ugv1"].positions_deg()


def test_a_serial_device_that_is_absent_is_not_reached(tmp_path, capsys):
    rc = main(["upload", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--params-dir", str(tmp_path),
               "--vehicle", "ugv1=/dev/ttyUSB_absent", "--vehicle", "ugv2=serial:///dev/ttyUSB_absent2:57600"])
    err = capsys.readouterr().err
    assert rc == 1 and "serial device /dev/ttyUSB_absent does not exist" in err, err


def test_the_mavsdk_url_spelling_that_mock_fleet_prints_works_for_upload(tmp_path, capsys):
    import fleet.mock as mock
    from mission_io.link import normalize_url

    assert normalize_url("udpin://127.0.0.1:14540") == "udpin:127.0.0.1:14540"
    assert normalize_url("udp://:14540") == "udpin:0.0.0.0:14540"
    assert normalize_url("tcpout://127.0.0.1:5760") == "tcp:127.0.0.1:5760"
    spec = mock.RoverSpec(sysid=1, home_lat_deg=47.3977, home_lon_deg=8.5456)
    with mock.MockFleet.spawn([spec]) as fleet:
        (r1,) = fleet.rovers
        url = r1.url.replace("udpout:", "udpout://")
        rc = main(["upload", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--only", "ugv1", "--vehicle", f"ugv1={url}",
                   "--params-dir", str(tmp_path)])
        captured = capsys.readouterr()
        assert rc == 0, captured.err
        assert "ugv1 (system 1): 5 items uploaded, verified" in captured.out


def test_qgc_exports_carry_the_origin_altitude_amsl_for_both_flavours(tmp_path, capsys):
    """PX4 missions have no home item, yet their .plan's plannedHomePosition gets the same altitude."""
    homes = {}
    for flavour in ("ardupilot", "px4"):
        out = tmp_path / flavour
        rc = main(["export", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--format", "qgc",
                   "--flavour", flavour, "--out-dir", str(out)])
        assert rc == 0, capsys.readouterr().err
        homes[flavour] = json.loads((out / "ugv1.plan").read_text())["mission"]["plannedHomePosition"]
    assert homes["ardupilot"][2] == pytest.approx(488.0, abs=0.01)
    assert homes["px4"] == pytest.approx(homes["ardupilot"], abs=1e-6)


def test_a_plan_that_failed_its_check_is_refused_unless_forced(tmp_path, capsys):
    data = json.loads(open("tests/data/mission_plan_small.json").read())
    data.setdefault("verification", {"coverage": 1.0, "target_cells": 1, "covered_cells": 1})
    data["verification"]["ok"] = False
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    rc = main(["export", str(bad), "--origin", ORIGIN, "--format", "wpl", "--out-dir", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "failed its own check" in err and "--force" in err
    assert not (tmp_path / "o").exists()
    rc = main(["export", str(bad), "--origin", ORIGIN, "--format", "wpl", "--out-dir", str(tmp_path / "o"), "--force"])
    assert rc == 0


def test_an_explicit_flavour_that_is_not_the_vehicles_is_refused_before_anything_changes(capsys):
    import fleet.mock as mock

    with mock.MockFleet.spawn([mock.RoverSpec(sysid=1, home_lat_deg=47.3977, home_lon_deg=8.5456)]) as fleet:
        (r1,) = fleet.rovers
        rc = main(["upload", "tests/data/mission_plan_small.json", "--origin", ORIGIN, "--only", "ugv1", "--vehicle", f"ugv1={r1.url}",
                   "--flavour", "px4"])
    captured = capsys.readouterr()
    assert rc == 1 and "heartbeat says ardupilot" in captured.err and "--flavour auto" in captured.err
    assert "set WP_SPEED" not in captured.out  # no parameter was changed


@pytest.mark.parametrize("fmt", ["qgc", "wpl"])
def test_an_exported_mission_carries_the_speed_the_plan_was_made_for(tmp_path, capsys, fmt):
    """A plan made for 1 m/s: the .plan says cruiseSpeed 1 (QGroundControl's time estimates) and both
    files hold a DO_CHANGE_SPEED 1 before the first waypoint; --speed overrides it."""
    from mission_io.wpl import read_wpl

    plan = json.loads(open("tests/data/mission_plan_small.json").read())
    plan["vehicle"] = {"steering": "skid", "robot_radius_m": 0.2, "clearance_m": 0.1, "speed_m_s": 1.0}
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))
    for speed, expected in ((None, 1.0), ("0.7", 0.7)):
        out = tmp_path / f"out-{expected}"
        rc = main(["export", str(path), "--origin", ORIGIN, "--format", fmt, "--out-dir", str(out)]
                  + (["--speed", speed] if speed else []))
        assert rc == 0, capsys.readouterr().err
        name = out / ("ugv1.plan" if fmt == "qgc" else "ugv1.waypoints")
        mission = read_qgc_plan(name) if fmt == "qgc" else read_wpl(name, "ugv1")
        speeds = [(k, i.param2) for k, i in enumerate(mission.items) if i.command == 178]
        first_nav = next(k for k, i in enumerate(mission.items) if i.command == 16 and k > 0)
        assert speeds == [(first_nav - 1, expected)], speeds
        if fmt == "qgc":
            doc = json.loads(name.read_text())["mission"]
            assert doc["cruiseSpeed"] == expected and doc["hoverSpeed"] == expected

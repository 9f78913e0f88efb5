"""Every parameter the upload changes is recorded with its old value; ``mtusp params restore`` puts it back."""

from __future__ import annotations

import json

import fleet.mock as mock
from mission_io.link import MavLink
from mission_io.paramrecord import ParamRecord, RecordedChange, merge_changes
from mission_io.params import VehicleParams
from mtusp.app import main

ORIGIN = "47.397742,8.545594,488"
NAMES = ("WP_SPEED", "WP_RADIUS", "WP_PIVOT_ANGLE")


def _params(url: str) -> dict:
    with MavLink(url) as link:
        link.wait_heartbeat(1, 5.0)
        return {n: v.value for n, v in VehicleParams(link, 1).read_many(list(NAMES)).items()}


def _plan(tmp_path, speed: float) -> str:
    plan = json.loads(open("tests/data/mission_plan_small.json").read())
    plan["vehicles"] = plan["vehicles"][:1]
    plan["objective"] = {"makespan": 300.0, "total": 300.0}
    plan["vehicle"] = {"steering": "skid", "speed_m_s": speed}
    path = tmp_path / f"plan-{speed:g}.json"
    path.write_text(json.dumps(plan))
    return str(path)


def test_upload_records_old_values_and_restore_puts_them_back(tmp_path, capsys):
    spec = mock.RoverSpec(sysid=1, home_lat_deg=47.397742, home_lon_deg=8.545594, upload_item_interval_ms=1)
    with mock.MockFleet.spawn([spec]) as fl:
        url = fl.rovers[0].url
        before = _params(url)
        assert before["WP_SPEED"] == 2.0
        assert main(["upload", _plan(tmp_path, 1.0), "--origin", ORIGIN, "--vehicle", f"ugv1={url}"]) == 0
        out = capsys.readouterr().out
        path = tmp_path / "params-ugv1.json"  # beside the plan
        assert f"ugv1: parameters changed are recorded in {path} (mtusp params restore {path})" in out
        # a second upload changes the speed again: the record keeps the value from before the first
        assert main(["upload", _plan(tmp_path, 1.5), "--origin", ORIGIN, "--vehicle", f"ugv1={url}"]) == 0
        capsys.readouterr()
        record = ParamRecord.read(path)
        got = {c.name: (c.old, c.new) for c in record.changes}
        assert got["WP_SPEED"] == (2.0, 1.5) and got["WP_RADIUS"][0] == before["WP_RADIUS"]
        assert record.vehicle == "ugv1" and record.sysid == 1 and record.url == url and len(record.uploads) == 2
        assert _params(url)["WP_SPEED"] == 1.5
        assert main(["params", "restore", str(path)]) == 0
        out = capsys.readouterr().out
        assert out.startswith("ugv1 (system 1): restored WP_SPEED 1.5 -> 2")
        assert _params(url) == before
        assert main(["params", "restore", str(path)]) == 0
        assert "already has its old value" in capsys.readouterr().out


def test_restore_errors(tmp_path, capsys):
    bad = tmp_path / "x.json"
    bad.write_text("{}")
    assert main(["params", "restore", str(bad)]) == 2
    assert "is not a parameter record" in capsys.readouterr().err
    rec = ParamRecord("ugv1", 1, "udpout:127.0.0.1:9", "ardupilot", (RecordedChange("WP_SPEED", 2.0, 1.0),))
    rec.write(tmp_path / "params-ugv1.json")
    assert main(["params", "restore", str(tmp_path / "params-ugv1.json"), "--vehicle", "ugv2=udpout:127.0.0.1:9"]) == 2
    assert "--vehicle ugv2: no record given for it" in capsys.readouterr().err
    assert main(["params", "restore", str(tmp_path / "params-ugv1.json"), "--heartbeat-timeout", "0.5"]) == 1
    assert "not restored: ugv1" in capsys.readouterr().err


def test_merge_keeps_the_first_old_value():
    class C:
        def __init__(self, name, old, new):
            self.name, self.old, self.new = name, old, new

    rec = ParamRecord("ugv1", 1, "u", "ardupilot")
    rec = merge_changes(rec, [C("WP_SPEED", 2.0, 1.0)])
    rec = merge_changes(rec, [C("WP_SPEED", 1.0, 3.0), C("WP_RADIUS", 1.0, 0.25)])
    assert [(c.name, c.old, c.new) for c in rec.changes] == [("WP_SPEED", 2.0, 3.0), ("WP_RADIUS", 1.0, 0.25)]
    assert ParamRecord.from_json(json.loads(json.dumps(rec.to_json()))) == rec


def test_run_records_what_its_bridges_set_in_the_log_and_beside_it_and_restores_it(tmp_path, capsys):
    from mission_io.geodesy import GeoFrame
    from mission_io.mcaplog.reader import iter_records
    from tests.app.scenarios import write_scenario

    lat, lon, alt = GeoFrame(47.397742, 8.545594, 488.0).to_wgs84(0.5, 0.5)
    spec = mock.RoverSpec(sysid=1, home_lat_deg=float(lat), home_lon_deg=float(lon), home_alt_m=float(alt),
                          time_scale=20.0)
    with mock.MockFleet.spawn([spec]) as fl:
        url = fl.rovers[0].url
        before = _params(url)
        sc = write_scenario(tmp_path / "s.toml", fl.rovers, map_name="empty-32-32")
        out = tmp_path / "out"
        rc = main(["run", sc, "--out-dir", str(out), "--restore-params"])
        text = capsys.readouterr().out
        assert rc == 0, text
        record = ParamRecord.read(out / "params-r1.json")
        got = {c.name: (c.old, c.new) for c in record.changes}
        assert got["WP_SPEED"] == (2.0, 1.0) and got["WP_RADIUS"][0] == before["WP_RADIUS"]
        logged = {(m.decoded()["name"], m.decoded()["old"], m.decoded()["new"])
                  for m in iter_records(out / "run.mcap", topics=["/params"])}
        assert ("WP_SPEED", 2.0, 1.0) in logged and len(logged) == len(record.changes)
        assert "r1 (system 1): restored WP_SPEED 1 -> 2" in text
        assert _params(url) == before

"""``mtusp upload`` applies the plan's navigation settings to each rover (mission_io.navsettings):
sets and prints them, refuses a rover that cannot drive the plan, keeps them with --keep-params;
against mock rovers over loopback. The rules themselves: tests/mission_io/test_navsettings.py."""

from __future__ import annotations

import json
from pathlib import Path

from fleet.mock import MockFleet, RoverSpec
from mission_io.link import MavLink
from mission_io.params import VehicleParams
from mtusp.app import main
from tests.mission_io.test_navsettings import FAST, HOME, SKID, _make_car


def _plan_file(tmp_path, vehicle: dict) -> str:
    plan = json.loads((Path(__file__).resolve().parents[1] / "data" / "mission_plan_small.json").read_text())
    plan["vehicle"] = vehicle
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))
    return str(path)


def test_mtusp_upload_sets_prints_refuses_and_keeps(tmp_path, capsys):
    specs = [RoverSpec(sysid=s, upload_item_interval_ms=1.0, **HOME) for s in (1, 2)]
    with MockFleet.spawn(specs) as f:
        with MavLink(f.rovers[1].url) as link:
            link.wait_heartbeat(2, timeout=5.0)
            _make_car(VehicleParams(link, 2, **FAST))
        skid = _plan_file(tmp_path, SKID.to_json())
        vehicles = ["--vehicle", f"ugv1={f.rovers[0].url}", "--vehicle", f"ugv2={f.rovers[1].url}"]
        rc = main(["upload", skid, "--origin", "47,8,0", *vehicles, "--timeout", "0.3"])
        out, err = capsys.readouterr()
        assert rc == 1
        assert "ugv1: skid steering (SERVO1_FUNCTION 73, SERVO3_FUNCTION 74); set WP_SPEED 2 -> 1, WP_RADIUS 1 -> 0.4" \
               in out
        assert "ugv1 (system 1): 5 items uploaded, verified" in out
        assert ("mtusp upload: vehicle ugv2 is a car-like rover (SERVO1_FUNCTION 26, SERVO3_FUNCTION 70) but the plan "
                "needs skid steering (turns in place); plan with --steering car --turn-radius R\n") in err
        assert "ugv2 (system 2):" not in out  # no mission went up
        slow = _plan_file(tmp_path, dict(SKID.to_json(), speed_m_s=0.5))
        rc = main(["upload", slow, "--origin", "47,8,0", "--vehicle", f"ugv1={f.rovers[0].url}", "--keep-params",
                   "--only", "ugv1",
                   "--timeout", "0.3"])
        out, _ = capsys.readouterr()
        assert rc == 0
        assert "ugv1: skid steering (SERVO1_FUNCTION 73, SERVO3_FUNCTION 74); kept (--keep-params) WP_SPEED 1 " \
               "(plan needs 0.5)" in out
        with MavLink(f.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            assert VehicleParams(link, 1, **FAST).get("WP_SPEED") == 1.0

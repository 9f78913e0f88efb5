"""mtusp download: one vehicle's mission read into a .plan or WPL file (in-process, the real dispatcher)."""

from __future__ import annotations

import pytest

from mtusp.app import main


def test_download_takes_one_vehicle(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["download", "--vehicle", "ugv1=udpout:127.0.0.1:9", "--vehicle", "ugv2=udpout:127.0.0.1:8",
              "--out", "x.plan"])
    assert exc.value.code == 2 and "given twice" in capsys.readouterr().err


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_a_rovers_mission_is_downloaded_with_its_flavour(flavour, tmp_path, capsys):
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.items import Mission, Waypoint
    from mission_io.link import MavLink
    from mission_io.protocol import upload_mission
    from mission_io.qgc_plan import read_qgc_plan

    mission = Mission.from_waypoints("ugv1", [Waypoint(47.0 + 1e-5 * i, 8.0) for i in range(4)], flavour)
    with MockFleet.spawn([RoverSpec(sysid=1, flavour=flavour, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        url = fleet.rovers[0].url
        with MavLink(url) as link:
            link.wait_heartbeat(1, 5.0)
            upload_mission(link, 1, mission, timeout_s=0.3, retries=3)
        out = tmp_path / "ugv1.plan"
        assert main(["download", "--vehicle", f"ugv1={url}", "--out", str(out), "--timeout", "0.3"]) == 0
    assert f"({flavour})" in capsys.readouterr().out
    back = read_qgc_plan(out)
    assert back.flavour == flavour and [w.latitude_deg for w in back.waypoints] == pytest.approx(
        [w.latitude_deg for w in mission.waypoints])

"""A survey's wiring (mtusp.app.launch.Survey) before and around a run: the Zenoh settings it hands
its bridges (the settings themselves: tests/fleet/test_zconfig.py), the unfinished log of a
crashed run set aside, the parameter records written as the bridges report changes. Whole runs
of a Survey: test_fleet_loop.py, test_routers.py, test_chaos.py, test_livesep.py and the others."""

from __future__ import annotations

import mtusp
from fleet.coordinator import CoordinatorConfig
from fleet.events import ParamsChanged
from fleet.scenario import VehicleEntry
from fleet.zconfig import ZenohSettings
from mission_io.geodesy import GeoFrame
from mission_io.mcaplog import RunLog, check_log
from mission_io.paramrecord import ParamRecord
from mtusp.app.launch import Survey


def _survey(out_dir, **kw) -> Survey:
    area = mtusp.read_map(mtusp.bundled_map("empty-32-32"))
    return Survey(area, GeoFrame(47.0, 8.0, 0.0), [VehicleEntry("ugv1", "udpout:127.0.0.1:1", sysid=4)],
                  CoordinatorConfig(sensor_range_m=8.0), out_dir, **kw)


def test_the_unfinished_log_of_a_crashed_run_is_kept_and_the_survey_writes_its_own(tmp_path):
    with RunLog(tmp_path / "run.mcap") as log:
        log.event("started", t_ns=1)
    with open(tmp_path / "run.mcap", "r+b") as f:      # killed mid-write: no footer
        f.truncate((tmp_path / "run.mcap").stat().st_size - 40)
    with _survey(tmp_path) as survey:
        assert survey.runlog.path == str(tmp_path / "run.mcap")
    (kept,) = tmp_path.glob("run-unfinished-*.mcap")
    assert check_log(kept) is not None                  # the crashed run's, as it was
    assert check_log(tmp_path / "run.mcap") is None     # the survey's own, closed whole


def test_parameter_changes_reported_by_a_bridge_are_recorded_beside_the_log_at_once(tmp_path):
    with _survey(tmp_path / "out", mcap=False) as survey:
        bus = survey.coordinator.bus
        bus.publish(ParamsChanged(vehicle="ugv1", changes=(("WP_SPEED", 2.0, 1.0),)))
        path = survey.param_records["ugv1"]
        assert path == tmp_path / "out" / "params-ugv1.json" and path.is_file()     # written at once
        bus.publish(ParamsChanged(vehicle="ugv1", changes=(("WP_SPEED", 1.0, 0.5), ("WP_RADIUS", 1.0, 0.4))))
        record = ParamRecord.read(path)
    assert (record.vehicle, record.sysid, record.url) == ("ugv1", 4, "udpout:127.0.0.1:1")
    # a parameter changed twice keeps its first old value: what a restore puts back
    assert {c.name: (c.old, c.new) for c in record.changes} == {"WP_SPEED": (2.0, 0.5), "WP_RADIUS": (1.0, 0.4)}
    assert survey.bridges == {} and survey.bridge_logs() == ()


def test_scenario_listen_given_empty_or_absent_and_bridges_keep_the_routers(tmp_path):
    from fleet.scenario import scenario_from_dict

    base = {"map": "empty-32-32", "origin": {"lat_deg": 47.0, "lon_deg": 8.0}, "planner": {"sensor_range_m": 8.0},
            "vehicles": [{"id": "ugv1", "url": "udpout:127.0.0.1:1"}]}
    hub = ("tcp/127.0.0.1:37447",)
    assert scenario_from_dict(base).zenoh_settings(default_listen=hub).listen == hub  # the hub by default
    sc = scenario_from_dict({**base, "zenoh": {"listen": [], "connect": ["tcp/127.0.0.1:7447"], "mode": "client",
                                               "namespace": "site-a"}})
    z = sc.zenoh_settings(default_listen=hub)
    assert z.listen == () and z.connect == ("tcp/127.0.0.1:7447",) and z.mode == "client"
    assert z.namespace == "site-a" and z.lease_ms is None
    routed = scenario_from_dict({**base, "zenoh": {"connect": ["tcp/127.0.0.1:7447"]}})
    assert routed.zenoh_settings(default_listen=hub).listen == ()  # behind routers: no listener unless told
    area = mtusp.read_map(mtusp.bundled_map("empty-32-32"))
    survey = Survey(area, GeoFrame(47.0, 8.0, 0.0), [VehicleEntry("ugv1", "udpout:127.0.0.1:1")],
                    CoordinatorConfig(sensor_range_m=8.0), tmp_path, zenoh=z, mcap=False)
    b = survey.bridge_zenoh()
    assert b.connect == ("tcp/127.0.0.1:7447",) and b.listen == () and b.mode == "client"
    assert b.namespace == "site-a"
    survey = Survey(area, GeoFrame(47.0, 8.0, 0.0), [VehicleEntry("ugv1", "udpout:127.0.0.1:1")],
                    CoordinatorConfig(sensor_range_m=8.0), tmp_path, zenoh=ZenohSettings(listen=("tcp/0.0.0.0:37999",)),
                    mcap=False)
    assert survey.bridge_zenoh().connect == ("tcp/127.0.0.1:37999",)

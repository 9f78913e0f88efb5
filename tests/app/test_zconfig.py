"""The Zenoh settings of a scenario as a run (``launch.Survey``) hands them to its bridges. The
settings themselves: tests/fleet/test_zconfig.py."""

from fleet.zconfig import ZenohSettings


def test_scenario_listen_given_empty_or_absent_and_bridges_keep_the_routers(tmp_path):
    import mtusp
    from fleet.coordinator import CoordinatorConfig
    from fleet.scenario import VehicleEntry, scenario_from_dict
    from mission_io.geodesy import GeoFrame
    from mtusp.app.launch import Survey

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

"""mission_io.flavour: the names, the one default, and an unknown flavour refused where it enters."""

import json

import pytest

from mission_io.errors import MissionInputError
from mission_io.flavour import DEFAULT_FLAVOUR, Flavour, flavour_or_default


def test_a_flavour_equals_its_name_and_travels_as_it():
    assert Flavour("px4") is Flavour.PX4 and Flavour.PX4 == "px4"
    assert json.dumps({"flavour": Flavour.ARDUPILOT}) == '{"flavour": "ardupilot"}'
    assert f"{Flavour.PX4}" == "px4"
    assert [f.value for f in Flavour] == ["ardupilot", "px4"]


def test_an_unknown_flavour_is_one_line_naming_the_known_ones():
    with pytest.raises(MissionInputError, match=r"^flavour 'px5' is not one of ardupilot, px4$"):
        Flavour("px5")
    with pytest.raises(ValueError):  # a MissionInputError is a ValueError too
        flavour_or_default("Ardupilot")


def test_the_first_flavour_given_else_the_default():
    assert DEFAULT_FLAVOUR is Flavour.ARDUPILOT
    assert flavour_or_default(None, "") is DEFAULT_FLAVOUR
    assert flavour_or_default(None, "px4", "ardupilot") is Flavour.PX4


def test_the_bridge_config_and_a_mission_refuse_an_unknown_flavour():
    from fleet.bridge import BridgeConfig
    from mission_io.items import Mission, Waypoint

    with pytest.raises(MissionInputError, match="flavour 'apm'"):
        BridgeConfig(vehicle="ugv1", url="udpin:0.0.0.0:14550", sysid=1, origin_lat_deg=47.0, origin_lon_deg=8.0,
                     flavour="apm")
    assert BridgeConfig(vehicle="ugv1", url="udpin:0.0.0.0:14550", sysid=1, origin_lat_deg=47.0,
                        origin_lon_deg=8.0, flavour="px4").flavour is Flavour.PX4
    with pytest.raises(MissionInputError, match="flavour 'qgc'"):
        Mission.from_waypoints("ugv1", [Waypoint(47.0, 8.0)], "qgc")
    assert Mission.from_waypoints("ugv1", [Waypoint(47.0, 8.0)]).flavour is DEFAULT_FLAVOUR

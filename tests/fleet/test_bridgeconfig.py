"""fleet.bridgeconfig: what one bridge needs, refused in one line when it is wrong."""

import pytest

from fleet.bridgeconfig import BridgeConfig
from mission_io.errors import MissionInputError
from mission_io.flavour import DEFAULT_FLAVOUR, Flavour

BASE = dict(vehicle="ugv1", url="udpin:0.0.0.0:14550", sysid=1, origin_lat_deg=47.0, origin_lon_deg=8.0)


def test_defaults_and_the_flavour_as_a_flavour():
    cfg = BridgeConfig(**BASE)
    assert cfg.flavour is DEFAULT_FLAVOUR and cfg.status_hz == 5.0 and cfg.first_window and cfg.vehicle_model is None
    assert BridgeConfig(**BASE, flavour="px4").flavour is Flavour.PX4


@pytest.mark.parametrize("change, message", [
    (dict(sysid=0), "sysid 0 must be 1..255"), (dict(status_hz=0.1), "status_hz 0.1"),
    (dict(heartbeat_timeout_s=0), "heartbeat_timeout_s 0"), (dict(vehicle="ugv 1"), "ugv 1"),
    (dict(vehicle="command"), "vehicle id 'command' is reserved: mtusp/fleet/command is the operator's"),
])
def test_bad_values_are_named(change, message):
    with pytest.raises(ValueError, match=message):
        BridgeConfig(**{**BASE, **change})


def test_an_unknown_flavour_is_the_flavours_error():
    with pytest.raises(MissionInputError, match="^flavour 'apm' is not one of ardupilot, px4$"):
        BridgeConfig(**BASE, flavour="apm")

"""mission_io.link: URLs, transports and heartbeats of one MAVLink link, against the mock rover."""

from __future__ import annotations

import pytest

from fleet.mock import MockFleet, RoverSpec
from mission_io.flavour import Flavour
from mission_io.items import Mission, Waypoint
from mission_io.link import MavLink, normalize_url
from mission_io.protocol import upload_mission

HOME = dict(home_lat_deg=47.0, home_lon_deg=8.0)
FAST = dict(timeout_s=0.3, retries=3)


def _mission(n: int, flavour: str) -> Mission:
    return Mission.from_waypoints("ugv1", [Waypoint(47.0 + 1e-5 * i, 8.0 + 2e-5 * i) for i in range(n)], flavour)


def test_tcp_rover():
    with MockFleet.spawn([RoverSpec(sysid=7, flavour="px4", **HOME)], transport="tcp") as fleet:
        url = fleet.rovers[0].url
        assert url.startswith("tcp:")
        with MavLink(url) as link:
            link.wait_heartbeat(7, 5.0)
            assert upload_mission(link, 7, _mission(50, "px4"), **FAST).verified


def test_links_refuse_bad_urls_and_closed_ports():
    import socket

    from mission_io.errors import LinkError

    with socket.socket() as s:  # a TCP port that was free a moment ago and is closed now
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(LinkError, match="is not udpout"):
        MavLink("ws://127.0.0.1:80")
    with pytest.raises(LinkError, match="does not exist"):  # a serial link is accepted, its device absent
        MavLink("serial:/dev/ttyUSB_absent")
    with pytest.raises(LinkError, match="HOST:PORT"):
        MavLink("udpout:127.0.0.1")
    with pytest.raises(LinkError, match="cannot connect"):
        MavLink(f"tcp:127.0.0.1:{port}")


def test_url_spellings_are_normalised_and_the_heartbeat_names_the_flavour():
    assert normalize_url("udp://:14540") == normalize_url("udpin://0.0.0.0:14540") == "udpin:0.0.0.0:14540"
    assert normalize_url("tcpout://127.0.0.1:5760") == "tcp:127.0.0.1:5760"
    with MockFleet.spawn([RoverSpec(sysid=3, flavour="px4", **HOME)]) as fleet, MavLink(fleet.rovers[0].url) as link:
        hb = link.wait_heartbeat(None, 5.0)  # the first autopilot heard
        assert hb.sysid == 3 and hb.flavour is Flavour.PX4 and not hb.armed
        assert 3 in link.systems()

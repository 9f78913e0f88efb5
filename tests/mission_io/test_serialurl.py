"""Serial link spellings: what is accepted, what each becomes, what is refused and why."""

import pytest

from mission_io.errors import LinkError, NotReachedError
from mission_io.link import MavLink, normalize_url
from mission_io.serialurl import SerialEndpoint, parse_serial


@pytest.mark.parametrize("url, normal", [
    ("/dev/ttyUSB0", "serial:/dev/ttyUSB0:57600"),
    ("/dev/ttyUSB0:115200", "serial:/dev/ttyUSB0:115200"),
    ("/dev/ttyUSB0,921600", "serial:/dev/ttyUSB0:921600"),               # pymavlink's own spelling
    ("serial:/dev/ttyACM0", "serial:/dev/ttyACM0:57600"),
    ("serial:/dev/ttyACM0:57600", "serial:/dev/ttyACM0:57600"),
    ("serial:///dev/ttyUSB0:57600", "serial:/dev/ttyUSB0:57600"),        # MAVSDK's
    ("serial:///dev/serial/by-id/usb-3DR_Radio-if00:57600", "serial:/dev/serial/by-id/usb-3DR_Radio-if00:57600"),
])
def test_serial_spellings_become_one(url, normal):
    assert normalize_url(url) == normal
    assert normalize_url(normal) == normal


@pytest.mark.parametrize("url, message", [
    ("serial:", "expected a device path"),
    ("serial:ttyUSB0", "expected a device path"),
    ("serial:///dev/", "expected a device path"),
    ("/dev/ttyUSB0:12345", "baud rate 12345 is not one of"),
])
def test_bad_serial_spellings_name_the_fault(url, message):
    with pytest.raises(LinkError, match=message):
        normalize_url(url)


def test_mavsdk_spelling_round_trips_and_an_absent_device_is_not_reached():
    ep = parse_serial("/dev/ttyUSB3")
    assert ep == SerialEndpoint("/dev/ttyUSB3", 57600) and ep.mavsdk_url == "serial:///dev/ttyUSB3:57600"
    assert parse_serial(ep.mavsdk_url) == ep
    with pytest.raises(NotReachedError, match="serial device /dev/ttyUSB_none does not exist"):
        MavLink("/dev/ttyUSB_none")


def test_a_line_nobody_drains_is_a_link_error_not_a_hang_or_a_print(capfd):
    """The rover's process stopped (SIGSTOP) on its pseudo-terminal: our writes fill the line's
    buffer; the one that does not fit within the write timeout is a LinkError; after SIGCONT the
    link works again."""
    import time

    from fleet.mock import MockFleet, RoverSpec

    with MockFleet.spawn([RoverSpec(sysid=6, home_lat_deg=47.3977, home_lon_deg=8.5456)], transport="serial") as fleet:
        rover = fleet.rovers[0]
        with MavLink(rover.url, heartbeat_period_s=0) as link:
            link.wait_heartbeat(6, timeout=5)
            rover.hang()
            try:
                t0 = time.monotonic()
                with pytest.raises(LinkError, match="the line did not take"):
                    for _ in range(100_000):
                        link.send(link.mav.heartbeat_encode(6, 8, 0, 0, 0))
                assert time.monotonic() - t0 < 30
            finally:
                rover.resume()
            link.send(link.mav.heartbeat_encode(6, 8, 0, 0, 0))  # drained again
    assert "is dead" not in capfd.readouterr().out

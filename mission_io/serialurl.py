"""Serial MAVLink links: a telemetry radio or a USB cable to the autopilot, and how they are spelt.

Accepted (all the same link): ``/dev/ttyUSB0``, ``/dev/ttyUSB0:57600``, ``serial:/dev/ttyUSB0``,
``serial:/dev/ttyUSB0:57600``, MAVSDK's ``serial:///dev/ttyUSB0:57600``, and pymavlink's
``/dev/ttyUSB0,57600``. The one spelling they become is ``serial:DEVICE:BAUD``
(:func:`mission_io.link.normalize_url`). Without a baud rate: 57600, the rate of a SiK telemetry
radio and of ArduPilot's TELEM ports (SERIALn_BAUD 57); a USB link to the autopilot ignores the
rate. The device must be an absolute path; whether it exists is found when the link is opened.

Writes to the line are bounded (:data:`WRITE_TIMEOUT_S`): a UART drains at its baud rate whoever
listens, but a pseudo-terminal whose reader is stopped, or a device that went away, would block
the sender for good or (pymavlink's own writer) print "Device ... is dead" and drop the message
silently; here either is a :class:`LinkError` to the sender.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from mission_io.errors import LinkError, NotReachedError

DEFAULT_BAUD = 57600
WRITE_TIMEOUT_S = 1.0
BAUDS = (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 921600,
         1000000, 1500000, 2000000)
SCHEME = "serial:"
MAVSDK_SCHEME = "serial://"


@dataclass(frozen=True)
class SerialEndpoint:
    device: str
    baud: int = DEFAULT_BAUD

    @property
    def url(self) -> str:
        """``serial:DEVICE:BAUD``, the normalised spelling."""
        return f"{SCHEME}{self.device}:{self.baud}"

    @property
    def mavsdk_url(self) -> str:
        """MAVSDK's spelling, ``serial://DEVICE:BAUD`` (``serial:///dev/ttyUSB0:57600``)."""
        return f"{MAVSDK_SCHEME}{self.device}:{self.baud}"


def is_serial(url: str) -> bool:
    """Whether ``url`` is spelt as a serial link (any accepted form)."""
    return isinstance(url, str) and (url.startswith(SCHEME) or url.startswith("/dev/"))


def parse_serial(url: str) -> SerialEndpoint:
    """The device and baud rate of a serial link in any accepted spelling; :class:`LinkError` names
    what is wrong (no device, a relative path, a baud rate that is not a standard one)."""
    rest = url[len(MAVSDK_SCHEME):] if url.startswith(MAVSDK_SCHEME) else (
        url[len(SCHEME):] if url.startswith(SCHEME) else url)
    device, baud_text = rest, ""
    for sep in (",", ":"):
        head, found, tail = rest.rpartition(sep)
        if found and head and tail.strip().isdigit():
            device, baud_text = head, tail.strip()
            break
    if not device.startswith("/") or device.endswith("/"):
        raise LinkError(f"serial link {url!r}: expected a device path such as /dev/ttyUSB0 "
                        "(spellings: /dev/ttyUSB0, serial:/dev/ttyUSB0:57600, serial:///dev/ttyUSB0:57600)")
    baud = int(baud_text) if baud_text else DEFAULT_BAUD
    if baud not in BAUDS:
        raise LinkError(f"serial link {url!r}: baud rate {baud} is not one of {', '.join(map(str, BAUDS))}")
    return SerialEndpoint(device, baud)


class _LineWriter:
    """What the MAVLink encoder writes to on a serial link: the port, each write bounded in time."""

    def __init__(self, port, device: str) -> None:
        self.port = port
        self.device = device

    def write(self, buf: bytes) -> int:
        try:
            return self.port.write(bytes(buf))
        except Exception as exc:  # pyserial's SerialTimeoutException / SerialException
            raise LinkError(f"serial device {self.device}: the line did not take {len(buf)} bytes "
                            f"({type(exc).__name__}: {exc})") from None


def open_serial(ep: SerialEndpoint, source_system: int, source_component: int):
    """A pymavlink connection on the serial line ``ep``, its writes bounded; an absent device is
    :class:`NotReachedError`, one we may not open a :class:`LinkError` naming the dialout group."""
    from pymavlink import mavutil

    if not os.path.exists(ep.device):
        raise NotReachedError(f"serial device {ep.device} does not exist (is the radio or cable plugged in?)")
    try:
        conn = mavutil.mavlink_connection(ep.device, baud=ep.baud, source_system=source_system,
                                          source_component=source_component, dialect="ardupilotmega",
                                          robust_parsing=True)
    except OSError as exc:  # pyserial's SerialException is an OSError
        hint = " (add the user to the dialout group)" if getattr(exc, "errno", None) == 13 else ""
        raise LinkError(f"cannot open serial device {ep.device}: {exc.strerror or exc}{hint}") from None
    conn.port.write_timeout = WRITE_TIMEOUT_S
    conn.mav.file = _LineWriter(conn.port, ep.device)
    return conn

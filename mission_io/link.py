"""One MAVLink 2 connection shared by everything that talks to the vehicles behind it.

:class:`MavLink` owns a pymavlink connection (``udpout:HOST:PORT``, ``udpin:HOST:PORT``,
``tcp:HOST:PORT``, ``serial:DEVICE:BAUD``), one reader thread that parses every datagram and hands each message
to the subscribers of its source system, a send lock (pymavlink's packer keeps sequence
numbers and signing timestamps, so one sender at a time), optional MAVLink 2 signing, and
a GCS heartbeat (system 255, component 190 by default) once a second from the reader
thread. Subscriber callbacks and taps run on the reader thread: keep them short.
"""

from __future__ import annotations

import logging
import os
import select
import socket
import threading
import time
from collections import defaultdict
from dataclasses import dataclass
from typing import Any, Callable

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402  (MAVLINK20 must be set first)

from mission_io.errors import LinkError, NoHeartbeatError, NotReachedError  # noqa: E402
from mission_io.autopilot import autopilot_of_heartbeat  # noqa: E402
from mission_io.flavour import Flavour  # noqa: E402
from mission_io.roundtrip import RoundTrip  # noqa: E402
from mission_io.serialurl import is_serial, open_serial, parse_serial  # noqa: E402

__all__ = ["MavLink", "Heartbeat", "MAV_COMP_ID_AUTOPILOT1", "normalize_url"]

log = logging.getLogger(__name__)

MAV_COMP_ID_AUTOPILOT1 = 1
MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
_SCHEMES = ("udpout:", "udpin:", "udp:", "tcp:")

Tap = Callable[[str, int, bytes, int], None]


@dataclass(frozen=True)
class Heartbeat:
    """The last HEARTBEAT of one system; ``t_ns`` is ``time.monotonic_ns()`` at arrival.

    ``signed``: the frame carried a signature (checked only when the link has a key)."""

    sysid: int
    compid: int
    vehicle_type: int
    autopilot: int
    base_mode: int
    custom_mode: int
    system_status: int
    signed: bool
    t_ns: int

    @property
    def flavour(self) -> Flavour | None:
        """The autopilot's :class:`~mission_io.flavour.Flavour`, or None for another autopilot."""
        autopilot = autopilot_of_heartbeat(self.autopilot)
        return autopilot.flavour if autopilot is not None else None

    @property
    def armed(self) -> bool:
        return bool(self.base_mode & 128)  # MAV_MODE_FLAG_SAFETY_ARMED


_MAVSDK_SCHEMES = {"udpin://": "udpin:", "udpout://": "udpout:", "tcpout://": "tcp:", "tcp://": "tcp:",
                   "udp://": "udpin:"}


def normalize_url(url: str) -> str:
    """A MAVLink URL as pymavlink spells it: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``;
    a serial link as ``serial:DEVICE:BAUD``.

    MAVSDK's spellings of the same endpoints are accepted too (``udpin://HOST:PORT``, the form
    ``mtusp mock-fleet`` prints as ``mavsdk_url``; ``udpout://``; ``tcpout://`` and ``tcp://``;
    ``udp://:PORT`` listens, as in MAVSDK; ``serial:///dev/ttyUSB0:57600``), and a serial device
    as ``/dev/ttyUSB0[:BAUD]`` or ``serial:/dev/ttyUSB0[:BAUD]`` (:mod:`mission_io.serialurl`).
    Anything else is a :class:`LinkError` naming the forms.
    """
    if not isinstance(url, str):
        raise LinkError(f"MAVLink URL {url!r} is not a string")
    if is_serial(url):
        return parse_serial(url).url
    for prefix, scheme in _MAVSDK_SCHEMES.items():
        if url.startswith(prefix):
            rest = url[len(prefix):]
            if rest.startswith(":"):
                rest = "0.0.0.0" + rest
            url = scheme + rest
            break
    _check_url(url)
    return url


def _check_url(url: str) -> None:
    if not isinstance(url, str) or not url.startswith(_SCHEMES):
        raise LinkError(f"MAVLink URL {url!r} is not udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT or "
                        "serial:DEVICE[:BAUD] (MAVSDK's udpin://HOST:PORT, udpout://HOST:PORT, tcpout://HOST:PORT, "
                        "serial:///dev/ttyUSB0:57600 and a bare /dev/ttyUSB0 work too)")
    rest = url.split(":", 1)[1]
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise LinkError(f"MAVLink URL {url!r}: expected HOST:PORT after the scheme")


def _open(url: str, source_system: int, source_component: int):
    """The pymavlink connection of a normalised URL; a serial device that is absent or not ours is
    :class:`NotReachedError` / :class:`LinkError` naming it."""
    if url.startswith("serial:"):
        return open_serial(parse_serial(url), source_system, source_component)
    try:
        return mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component,
                                          dialect="ardupilotmega", robust_parsing=True, retries=1,
                                          reconnect_delay=0.1)
    except OSError as exc:
        raise LinkError(f"cannot open {url}: {exc.strerror or exc}") from None


class MavLink:
    """A MAVLink 2 connection with a reader thread demultiplexing by source system."""

    def __init__(self, url: str, *, signing_key: bytes | None = None, source_system: int = 255,
                 source_component: int = 190, heartbeat_period_s: float = 1.0,
                 connect_timeout_s: float = 2.0) -> None:
        url = normalize_url(url)
        if signing_key is not None and len(signing_key) != 32:
            raise LinkError(f"signing key must be 32 bytes, got {len(signing_key)}")
        self.url = url
        self.source_system = source_system
        self.source_component = source_component
        if url.startswith("tcp:"):  # fail fast and quietly; pymavlink's own retry prints and sleeps
            host, _, port = url[4:].rpartition(":")
            try:
                socket.create_connection((host, int(port)), timeout=connect_timeout_s).close()
            except OSError as exc:
                raise NotReachedError(f"cannot connect to {url}: {exc.strerror or exc}") from None
        self._conn = _open(url, source_system, source_component)
        self.mav = self._conn.mav
        self.mav.robust_parsing = True
        self._tcp = url.startswith("tcp:")
        self._serial = url.startswith("serial:")
        self.signed = signing_key is not None
        if signing_key is not None:
            self._conn.setup_signing(bytes(signing_key), sign_outgoing=True)
        self._send_lock = threading.Lock()
        self._state_lock = threading.Condition()
        self._subs: dict[int, dict[int, Callable[[Any], None]]] = defaultdict(dict)
        self._taps: dict[int, Tap] = {}
        self._next_handle = 0
        self._heartbeats: dict[int, Heartbeat] = {}
        self._rx_count: dict[int, int] = defaultdict(int)
        self.signature_failures: dict[int, int] = defaultdict(int)  # signed, wrong signature
        self.unsigned_rejected: dict[int, int] = defaultdict(int)  # unsigned, and we sign
        self._target_locks: dict[int, threading.RLock] = defaultdict(threading.RLock)
        self._round_trips: dict[int, RoundTrip] = defaultdict(RoundTrip)
        self._heartbeat_period_s = heartbeat_period_s
        self.mav.set_send_callback(self._on_send)
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._read_loop, name=f"mavlink-{url}", daemon=True)
        self._thread.start()

    # -- public ---------------------------------------------------------------------------
    def __enter__(self) -> "MavLink":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the reader and close the connection (idempotent)."""
        if self._closed.is_set():
            return
        self._closed.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        try:
            self._conn.close()
        except OSError:
            pass

    @property
    def closed(self) -> bool:
        return self._closed.is_set()

    def send(self, msg: Any) -> None:
        """Pack (sign) and send one pymavlink message; thread-safe."""
        if self._closed.is_set():
            raise LinkError(f"{self.url}: link is closed")
        with self._send_lock:
            try:
                self.mav.send(msg)
            except OSError as exc:
                raise LinkError(f"{self.url}: send failed: {exc.strerror or exc}") from None

    def subscribe(self, sysid: int, callback: Callable[[Any], None]) -> int:
        """Call ``callback(msg)`` (reader thread) for every message from ``sysid``; returns a handle."""
        with self._state_lock:
            self._next_handle += 1
            self._subs[sysid][self._next_handle] = callback
            return self._next_handle

    def unsubscribe(self, handle: int) -> None:
        with self._state_lock:
            for subs in self._subs.values():
                subs.pop(handle, None)

    def add_tap(self, callback: Tap) -> int:
        """``callback(direction, sysid, raw, t_ns)`` for every frame: ``"rx"`` with the source
        system, ``"tx"`` with the target system (0 for broadcast such as our heartbeat); ``raw``
        is the frame byte for byte (signature included), ``t_ns`` is ``time.time_ns()``."""
        with self._state_lock:
            self._next_handle += 1
            self._taps[self._next_handle] = callback
            return self._next_handle

    def remove_tap(self, handle: int) -> None:
        with self._state_lock:
            self._taps.pop(handle, None)

    def target_lock(self, sysid: int) -> "threading.RLock":
        """The lock that serialises mission transactions with one system on this link."""
        with self._state_lock:
            return self._target_locks[sysid]

    def round_trip(self, sysid: int) -> RoundTrip:
        """The measured round trip to one system on this link (:mod:`mission_io.roundtrip`), shared by
        every exchange with it."""
        with self._state_lock:
            return self._round_trips[sysid]

    def heartbeat(self, sysid: int) -> Heartbeat | None:
        with self._state_lock:
            return self._heartbeats.get(sysid)

    def systems(self) -> list[int]:
        """Systems whose autopilot (component 1) has sent a heartbeat, in order of first sight."""
        with self._state_lock:
            return list(self._heartbeats)

    def wait_heartbeat(self, sysid: int | None = None, timeout: float = 3.0,
                       exclude: set[int] | frozenset[int] = frozenset()) -> Heartbeat:
        """Block until an autopilot heartbeat from ``sysid`` (None: any system not in
        ``exclude``) has been seen; raise :class:`NoHeartbeatError` naming it otherwise."""
        deadline = time.monotonic() + timeout
        with self._state_lock:
            while True:
                if sysid is not None and sysid in self._heartbeats:
                    return self._heartbeats[sysid]
                if sysid is None:
                    for sid, hb in self._heartbeats.items():
                        if sid not in exclude:
                            return hb
                left = deadline - time.monotonic()
                if left <= 0 or self._closed.is_set():
                    break
                self._state_lock.wait(min(left, 0.5))
        who = f"system {sysid}" if sysid is not None else "any autopilot"
        raise NoHeartbeatError(f"no heartbeat from {who} on {self.url} within {timeout:g} s"
                               + self.silence_hint(sysid))

    def silence_hint(self, sysid: int | None) -> str:
        """Why a system may seem silent: bad signatures or unsigned traffic (for error texts)."""
        with self._state_lock:
            if sysid is not None:
                bad = self.signature_failures.get(sysid, 0)
                good = self._rx_count.get(sysid, 0)
            else:
                bad = sum(self.signature_failures.values())
                good = sum(self._rx_count.values())
            hb = self._heartbeats.get(sysid) if sysid is not None else None
        with self._state_lock:
            unsigned = (self.unsigned_rejected.get(sysid, 0) if sysid is not None
                        else sum(self.unsigned_rejected.values()))
        if unsigned and not bad:
            return (f" ({unsigned} unsigned message(s) from "
                    f"{'system %d' % sysid if sysid is not None else 'the link'} were dropped: "
                    "the vehicle does not sign, and this link has a signing key)")
        if bad:
            return (f" ({bad} message(s) from {'system %d' % sysid if sysid is not None else 'the link'}"
                    " failed the signature check: wrong signing key?)")
        if hb is not None and hb.signed and not self.signed:
            return " (the vehicle signs its messages and we have no signing key: it may refuse ours)"
        if sysid is not None and good == 0 and self._rx_count:
            return f" (other systems are heard: {sorted(self._rx_count)})"
        return ""

    # -- reader thread ----------------------------------------------------------------------
    def _on_send(self, msg: Any) -> None:
        taps = self._taps
        if taps:
            raw = bytes(msg.get_msgbuf())
            target = getattr(msg, "target_system", 0)
            t_ns = time.time_ns()
            for tap in list(taps.values()):
                try:
                    tap("tx", target, raw, t_ns)
                except Exception:  # a logging tap must never break the link
                    log.exception("%s: tx tap failed", self.url)

    def _send_heartbeat(self) -> None:
        msg = self.mav.heartbeat_encode(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0)
        try:
            self.send(msg)
        except LinkError:
            pass

    def _read_loop(self) -> None:
        conn = self._conn
        fd = conn.port.fileno()
        next_hb = time.monotonic()
        while not self._closed.is_set():
            now = time.monotonic()
            if self._heartbeat_period_s > 0 and now >= next_hb:
                self._send_heartbeat()
                next_hb = now + self._heartbeat_period_s
            try:
                ready, _, _ = select.select([fd], [], [], max(0.0, min(0.1, next_hb - now)))
            except (OSError, ValueError):
                break
            if not ready:
                continue
            try:
                if self._tcp:
                    data = conn.port.recv(65536)
                    if not data:
                        log.warning("%s: connection closed by peer", self.url)
                        break
                elif self._serial:
                    data = conn.port.read(65536)  # timeout 0: what has arrived
                else:
                    data = conn.recv()
            except OSError as exc:
                if self._closed.is_set():
                    break
                if self._serial:  # pyserial: readable but no data is an unplugged device
                    log.warning("%s: serial device gone: %s", self.url, exc)
                    break
                log.debug("%s: recv: %s", self.url, exc)
                continue
            if not data:
                continue
            try:
                msgs = conn.mav.parse_buffer(data)
            except Exception as exc:  # robust_parsing makes this rare; never kill the reader
                log.debug("%s: parse error: %s", self.url, exc)
                continue
            if msgs:
                self._dispatch(msgs)
        self._closed.set()
        with self._state_lock:
            self._state_lock.notify_all()

    def _dispatch(self, msgs: list) -> None:
        t_ns = time.time_ns()
        for msg in msgs:
            mtype = msg.get_type()
            if mtype == "BAD_DATA":
                reason = getattr(msg, "reason", "")
                raw = msg.get_msgbuf()
                if "signature" in str(reason) and len(raw) > 6 and raw[0] == 0xFD:
                    with self._state_lock:
                        if raw[2] & 0x01:
                            self.signature_failures[raw[5]] += 1
                        else:
                            self.unsigned_rejected[raw[5]] += 1
                continue
            sysid = msg.get_srcSystem()
            if self._taps:
                raw = bytes(msg.get_msgbuf())
                for tap in list(self._taps.values()):
                    try:
                        tap("rx", sysid, raw, t_ns)
                    except Exception:
                        log.exception("%s: rx tap failed", self.url)
            if mtype == "HEARTBEAT" and msg.get_srcComponent() == MAV_COMP_ID_AUTOPILOT1:
                buf = msg.get_msgbuf()  # signed: MAVLink 2 incompat flag 0x01 (set even if unchecked)
                signed = bool(len(buf) > 2 and buf[0] == 0xFD and buf[2] & 0x01)
                hb = Heartbeat(sysid, msg.get_srcComponent(), msg.type, msg.autopilot, msg.base_mode,
                               msg.custom_mode, msg.system_status, signed, time.monotonic_ns())
                with self._state_lock:
                    self._heartbeats[sysid] = hb
                    self._rx_count[sysid] += 1
                    self._state_lock.notify_all()
            else:
                self._rx_count[sysid] += 1
            subs = self._subs.get(sysid)
            if subs:
                for callback in list(subs.values()):
                    try:
                        callback(msg)
                    except Exception:
                        log.exception("%s: subscriber of system %d failed", self.url, sysid)

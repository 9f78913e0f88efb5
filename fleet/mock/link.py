"""The rover's end of the link: a UDP or TCP server on loopback, or a serial line, with faults.

UDP works like ArduPilot SITL's serial-over-UDP: the rover binds its port and
replies to the addresses it has heard from (every peer heard in the last
``PEER_TIMEOUT_S``, so a bridge and a ground station can listen at once); it
sends nothing until a client has sent it something. TCP is a server accepting
any number of clients, each getting all output. Serial is one line (a device, or a pty the
rover opens: :mod:`fleet.mock.serialport`): output goes out whether anyone listens or not, as
an autopilot's telemetry port sends.

Faults live here: message loss in each direction (seeded), one-way latency, and
``dropped`` (all output stops, input is ignored). With a signing key, incoming
messages must carry a valid MAVLink 2 signature (unsigned RADIO_STATUS excepted,
as in ArduPilot) and the rovers' encoders sign everything they send.
"""

from __future__ import annotations

import asyncio
import logging
import os
import random
import time
from typing import Callable

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from fleet.mock.serialport import SerialPort  # noqa: E402

log = logging.getLogger(__name__)

PEER_TIMEOUT_S = 10.0
_MAX_PEERS = 16
_UNSIGNED_OK = frozenset({109, 166})  # RADIO_STATUS, RADIO


def signing_timestamp() -> int:
    """MAVLink signing timestamp now: 10 us units since 2015-01-01."""
    return int((time.time() - 1420070400) * 100_000)


def configure_signing(mav: "mavlink.MAVLink", key: bytes | None, link_id: int = 0) -> None:
    """Make ``mav`` sign what it sends and check what it parses with ``key`` (None: off)."""
    if key is None:
        return
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    mav.signing.timestamp = signing_timestamp()
    mav.signing.allow_unsigned_callback = lambda _mav, msg_id: msg_id in _UNSIGNED_OK


class Link:
    """One listening port; ``on_message(msg)`` receives every good message."""

    def __init__(self, *, transport: str, host: str, port: int, on_message: Callable[[object], None],
                 loss: float = 0.0, loss_seed: int = 0, latency_ms: float = 0.0,
                 signing_key: bytes | None = None, serial_device: str | None = None, baud: int = 57600) -> None:
        if transport not in ("udp", "tcp", "serial"):
            raise ValueError(f"transport={transport!r} must be 'udp', 'tcp' or 'serial'")
        if (transport == "serial") != (serial_device is not None):
            raise ValueError("a serial link needs serial_device (a device path or 'pty'), and only it")
        self.transport_kind = transport
        self.host = host
        self.port = port
        self._on_message = on_message
        self.loss = loss
        self._rng = random.Random(loss_seed)
        self.latency_s = latency_ms / 1000.0
        self.signing_key = signing_key
        self.dropped = False
        self.rejected = 0          # messages refused (bad or missing signature, bad CRC)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._udp: asyncio.DatagramTransport | None = None
        self._udp_peers: dict[tuple, tuple[float, object]] = {}  # addr -> (last heard, parser)
        self._tcp_server: asyncio.base_events.Server | None = None
        self._tcp_clients: dict[asyncio.Transport, object] = {}
        self._serial = SerialPort(serial_device, baud) if serial_device is not None else None
        self._serial_parser = None
        self.serial_path: str | None = None     # what clients open (the pty's other end)

    # ------------------------------------------------------------------ set-up
    def new_parser(self) -> "mavlink.MAVLink":
        parser = mavlink.MAVLink(None, 0, 0)
        parser.robust_parsing = True
        configure_signing(parser, self.signing_key)
        return parser

    async def start(self) -> int:
        """Bind and listen; returns the port actually bound."""
        self._loop = asyncio.get_running_loop()
        if self._serial is not None:
            self.serial_path = self._serial.open()
            self._serial_parser = self.new_parser()
            self._loop.add_reader(self._serial.fd, self._serial_readable)
            self.port = 0
        elif self.transport_kind == "udp":
            transport, _ = await self._loop.create_datagram_endpoint(
                lambda: _UdpProtocol(self), local_addr=(self.host, self.port))
            self._udp = transport
            self.port = transport.get_extra_info("sockname")[1]
        else:
            self._tcp_server = await self._loop.create_server(
                lambda: _TcpProtocol(self), host=self.host, port=self.port)
            self.port = self._tcp_server.sockets[0].getsockname()[1]
        return self.port

    def close(self) -> None:
        if self._serial is not None and self._serial.fd is not None:
            if self._loop is not None:
                self._loop.remove_reader(self._serial.fd)
            self._serial.close()
        if self._udp is not None:
            self._udp.close()
        if self._tcp_server is not None:
            self._tcp_server.close()
        for client in list(self._tcp_clients):
            client.close()

    # ----------------------------------------------------------------- receive
    def _parse(self, parser, data: bytes) -> None:
        if self.dropped:
            return
        try:
            messages = parser.parse_buffer(data) or []
        except mavlink.MAVError:
            self.rejected += 1
            return
        for msg in messages:
            if msg.get_type() == "BAD_DATA":
                self.rejected += 1
                continue
            if self.loss and self._rng.random() < self.loss:
                continue
            if self.latency_s:
                self._loop.call_later(self.latency_s, self._deliver, msg)
            else:
                self._deliver(msg)

    def _deliver(self, msg) -> None:
        if not self.dropped:
            self._on_message(msg)

    def _serial_readable(self) -> None:
        data = self._serial.read()
        if data:
            self._parse(self._serial_parser, data)
            return
        # readable without data: the far end hung up; look again in a while instead of spinning
        self._loop.remove_reader(self._serial.fd)
        self._loop.call_later(0.5, lambda: self._serial.fd is not None and self._loop.add_reader(
            self._serial.fd, self._serial_readable))

    def datagram(self, data: bytes, addr) -> None:
        now = time.monotonic()
        entry = self._udp_peers.get(addr)
        parser = entry[1] if entry else self.new_parser()
        self._udp_peers[addr] = (now, parser)
        if len(self._udp_peers) > _MAX_PEERS:
            oldest = min(self._udp_peers, key=lambda a: self._udp_peers[a][0])
            del self._udp_peers[oldest]
        self._parse(parser, data)

    # -------------------------------------------------------------------- send
    def send(self, buf: bytes) -> None:
        """Send one packed MAVLink frame to every peer (subject to the faults)."""
        if self.dropped:
            return
        if self.loss and self._rng.random() < self.loss:
            return
        if self.latency_s:
            self._loop.call_later(self.latency_s, self._transmit, bytes(buf))
        else:
            self._transmit(buf)

    def _transmit(self, buf: bytes) -> None:
        if self.dropped:
            return
        if self._serial is not None:
            if self._serial.fd is not None:
                self._serial.write(buf)
        elif self._udp is not None:
            now = time.monotonic()
            latest = max(self._udp_peers.values(), key=lambda e: e[0], default=None)
            for addr, (heard, _) in list(self._udp_peers.items()):
                if now - heard <= PEER_TIMEOUT_S or (latest is not None and heard == latest[0]):
                    self._udp.sendto(buf, addr)
        else:
            for client in list(self._tcp_clients):
                if not client.is_closing():
                    client.write(buf)

    def has_peer(self) -> bool:
        return bool(self._udp_peers) or bool(self._tcp_clients) or self._serial is not None


class _UdpProtocol(asyncio.DatagramProtocol):
    def __init__(self, link: Link) -> None:
        self.link = link

    def datagram_received(self, data: bytes, addr) -> None:
        self.link.datagram(data, addr)

    def error_received(self, exc: Exception) -> None:  # e.g. ICMP port unreachable
        log.debug("udp error on port %d: %s", self.link.port, exc)


class _TcpProtocol(asyncio.Protocol):
    def __init__(self, link: Link) -> None:
        self.link = link
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport) -> None:
        self.transport = transport
        self.link._tcp_clients[transport] = self.link.new_parser()

    def data_received(self, data: bytes) -> None:
        parser = self.link._tcp_clients.get(self.transport)
        if parser is not None:
            self.link._parse(parser, data)

    def connection_lost(self, exc) -> None:
        self.link._tcp_clients.pop(self.transport, None)


class Sink:
    """The file a rover's pymavlink encoder writes to: forwards frames to the link."""

    def __init__(self, link: Link) -> None:
        self.link = link

    def write(self, buf: bytes) -> None:
        self.link.send(buf)

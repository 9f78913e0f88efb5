"""Zenoh session configuration for the fleet.

Default: peer mode over loopback with no router. The coordinator listens on
``tcp/127.0.0.1:<port>``; every bridge connects to it. Multicast scouting is
off (nothing leaves the machine unless asked), and the link lease is short
(1 s, keep-alive every 250 ms) so a hung process is noticed within ~1 s.

For a fleet spread over machines, give a JSON5 config file (``config_file``)
with ``connect/endpoints`` pointing at one or more routers; our settings are
applied on top of it only where the caller passes them explicitly.
"""

from __future__ import annotations

import json
import logging
import socket
from dataclasses import dataclass
from pathlib import Path

from fleet.errors import FleetError

log = logging.getLogger(__name__)

DEFAULT_LEASE_MS = 1000
DEFAULT_KEEP_ALIVE = 4  # keep-alive messages per lease period


@dataclass(frozen=True)
class ZenohSettings:
    """How one fleet process opens its Zenoh session.

    ``listen``/``connect`` are Zenoh endpoints (``tcp/127.0.0.1:7447``);
    ``config_file`` is a JSON5 Zenoh config read first (routers, TLS...);
    ``lease_ms`` is the link lease after which a silent peer is dropped.
    """

    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    lease_ms: int = DEFAULT_LEASE_MS
    mode: str = "peer"
    multicast_scouting: bool = False

    def __post_init__(self) -> None:
        if self.mode not in ("peer", "client", "router"):
            raise ValueError(f"zenoh mode {self.mode!r} must be peer, client or router")
        if not (50 <= int(self.lease_ms) <= 600_000):
            raise ValueError(f"lease_ms {self.lease_ms} must be between 50 and 600000")
        object.__setattr__(self, "listen", tuple(self.listen))
        object.__setattr__(self, "connect", tuple(self.connect))

    def to_args(self) -> list[str]:
        """Command-line flags that reproduce these settings (for child processes)."""
        args: list[str] = []
        for e in self.connect:
            args += ["--zenoh-connect", e]
        for e in self.listen:
            args += ["--zenoh-listen", e]
        if self.config_file:
            args += ["--zenoh-config", str(self.config_file)]
        args += ["--zenoh-lease-ms", str(int(self.lease_ms))]
        return args


def build_config(settings: ZenohSettings):
    """A ``zenoh.Config`` for ``settings``."""
    import zenoh

    if settings.config_file:
        path = Path(settings.config_file)
        if not path.is_file():
            raise FleetError(f"zenoh config file {str(path)!r} does not exist")
        try:
            config = zenoh.Config.from_file(str(path))
        except Exception as exc:  # zenoh raises its own ZError
            raise FleetError(f"zenoh config file {str(path)!r}: {exc}") from None
    else:
        config = zenoh.Config()
        config.insert_json5("mode", json.dumps(settings.mode))
        config.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
        config.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
    if settings.config_file and settings.listen:
        config.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
    if settings.connect:
        config.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    config.insert_json5("transport/link/tx/lease", str(int(settings.lease_ms)))
    config.insert_json5("transport/link/tx/keep_alive", str(DEFAULT_KEEP_ALIVE))
    return config


def open_session(settings: ZenohSettings):
    """Open a Zenoh session; raises FleetError naming the endpoints if it fails."""
    import zenoh

    try:
        session = zenoh.open(build_config(settings))
    except zenoh.ZError as exc:
        raise FleetError(
            f"cannot open zenoh session (listen={list(settings.listen)}, "
            f"connect={list(settings.connect)}): {exc}"
        ) from None
    log.debug("zenoh session %s open (listen=%s connect=%s)", session.zid(), settings.listen, settings.connect)
    return session


def free_tcp_port(host: str = "127.0.0.1") -> int:
    """A TCP port that was free a moment ago (bind to port 0 and release)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def loopback_endpoint(port: int | None = None) -> str:
    """``tcp/127.0.0.1:<port>``, with a fresh free port if none is given."""
    return f"tcp/127.0.0.1:{port if port is not None else free_tcp_port()}"


def start_router(listen: str = "tcp/0.0.0.0:7447"):
    """Run a Zenoh router inside this Python process (where no ``zenohd`` exists).

    Returns the session; the router lives until it is closed. Fleet processes
    on other machines reach it with ``connect/endpoints`` in their config.
    """
    return open_session(ZenohSettings(listen=(listen,), mode="router"))


def add_zenoh_arguments(parser, listen_help: str | None = None) -> None:
    """The ``--zenoh-*`` flags every fleet process takes (the CLI's ``run`` and the bridge)."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to connect to, e.g. tcp/127.0.0.1:37447 (repeatable)")
    g.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT",
                   help=listen_help or "endpoint to listen on (repeatable)")
    g.add_argument("--zenoh-config", metavar="FILE.json5",
                   help="a Zenoh config file (routers in connect/endpoints, TLS ...)")
    g.add_argument("--zenoh-lease-ms", type=int, default=None, metavar="MS",
                   help=f"link lease: a silent peer is dropped after this long (default {DEFAULT_LEASE_MS})")


def settings_from_args(args) -> ZenohSettings:
    """:class:`ZenohSettings` from the flags of :func:`add_zenoh_arguments`."""
    lease = args.zenoh_lease_ms if args.zenoh_lease_ms is not None else DEFAULT_LEASE_MS
    return ZenohSettings(listen=tuple(args.zenoh_listen), connect=tuple(args.zenoh_connect),
                         config_file=args.zenoh_config, lease_ms=lease)

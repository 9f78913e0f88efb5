"""Zenoh session configuration for the fleet, and what overrides what.

Without a config file: peer mode over loopback with no router. The coordinator listens
(``tcp/127.0.0.1:<port>``) and every bridge connects to it; multicast scouting is off
(nothing leaves the machine unless asked); the link lease is short (1 s, 4 keep-alives per
lease) so a hung process is noticed within ~1 s; a lost connection is retried every 0.25 s
growing to 1 s, so a restarted router is found again within about a second.

With a JSON5 config file (``config_file``: routers, TLS, user/password, ...) the file is read
as it is; only the settings a caller gives explicitly are applied on top of it: a non-empty
``listen`` or ``connect``, ``mode``, ``lease_ms``, ``keep_alive`` and ``namespace``. Nothing
else of ours is imposed on a file (no listener, no lease, no retry period).

``namespace`` is Zenoh's session namespace: every key of :mod:`fleet.keys` travels as
``<namespace>/<key>``, so several fleets share one router without seeing each other.
"""

from __future__ import annotations

import json
import logging
import socket
from dataclasses import dataclass, field
from pathlib import Path

from fleet.errors import FleetError, UnreachableError

log = logging.getLogger(__name__)

DEFAULT_LEASE_MS = 1000
DEFAULT_KEEP_ALIVE = 4  # keep-alive messages per lease period
DEFAULT_MODE = "peer"
DEFAULT_COORDINATOR_PORT = 37447
# How a lost connection (a router restart) is retried, without a config file.
DEFAULT_RETRY = {"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 2}
MODES = ("peer", "client", "router")


@dataclass(frozen=True, kw_only=True)
class ZenohSettings:
    """How one fleet process opens its Zenoh session.

    ``listen``/``connect`` are Zenoh endpoints (``tcp/127.0.0.1:7447``, ``tls/host:7447``);
    ``config_file`` is a JSON5 Zenoh config read first (routers, TLS, user/password ...);
    ``lease_ms`` (a silent peer is dropped after it), ``keep_alive`` (per lease) and
    ``mode`` are None when not given: our defaults without a file, the file's with one.
    ``namespace`` prefixes every key on the wire (one fleet per namespace on a router).
    """

    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    lease_ms: int | None = None
    keep_alive: int | None = None
    mode: str | None = None
    namespace: str | None = None
    multicast_scouting: bool = False

    def __post_init__(self) -> None:
        from fleet.keys import check_namespace

        if self.mode is not None and self.mode not in MODES:
            raise ValueError(f"zenoh mode {self.mode!r} must be peer, client or router")
        if self.lease_ms is not None and not (50 <= int(self.lease_ms) <= 600_000):
            raise ValueError(f"lease_ms {self.lease_ms} must be between 50 and 600000")
        if self.keep_alive is not None and not (1 <= int(self.keep_alive) <= 100):
            raise ValueError(f"keep_alive {self.keep_alive} must be between 1 and 100 per lease")
        if self.namespace is not None:
            check_namespace(self.namespace)
        for name in ("listen", "connect"):
            value = getattr(self, name)
            if isinstance(value, str):
                raise ValueError(f"zenoh {name} {value!r} must be a list of endpoints, not one string")
            object.__setattr__(self, name, tuple(str(e) for e in value))
            for endpoint in getattr(self, name):
                check_endpoint(endpoint, f"zenoh {name} endpoint")
        if self.config_file is not None:
            object.__setattr__(self, "config_file", str(self.config_file))

    @property
    def effective_mode(self) -> str:
        """The mode as given, else the file's, else peer."""
        if self.mode is not None:
            return self.mode
        if self.config_file:
            try:
                return json.loads(build_config(self).get_json("mode")) or DEFAULT_MODE
            except Exception:
                return DEFAULT_MODE
        return DEFAULT_MODE

    def to_args(self) -> list[str]:
        """Command-line flags that reproduce these settings (for child processes)."""
        args: list[str] = []
        for e in self.connect:
            args += ["--zenoh-connect", e]
        for e in self.listen:
            args += ["--zenoh-listen", e]
        if self.config_file:
            args += ["--zenoh-config", str(self.config_file)]
        if self.mode is not None:
            args += ["--zenoh-mode", self.mode]
        if self.lease_ms is not None:
            args += ["--zenoh-lease-ms", str(int(self.lease_ms))]
        if self.keep_alive is not None:
            args += ["--zenoh-keep-alive", str(int(self.keep_alive))]
        if self.namespace is not None:
            args += ["--namespace", self.namespace]
        return args


_IP_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws")
_OTHER_PROTOCOLS = ("unixsock-stream", "unixpipe", "serial", "vsock")


def check_endpoint(endpoint: str, what: str = "zenoh endpoint") -> None:
    """Raise ValueError, naming ``endpoint``, unless it reads ``<protocol>/<host>:<port>`` (or a
    non-IP Zenoh locator such as ``unixsock-stream/<path>``); metadata after ``?`` or ``#`` is kept."""
    locator = endpoint.split("?", 1)[0].split("#", 1)[0]
    proto, sep, address = locator.partition("/")
    form = "<protocol>/<host>:<port>, e.g. tcp/127.0.0.1:7447"
    if not sep or not address:
        raise ValueError(f"{what} {endpoint!r} is not of the form {form}")
    if proto in _OTHER_PROTOCOLS:
        return
    if proto not in _IP_PROTOCOLS:
        raise ValueError(f"{what} {endpoint!r}: unknown protocol {proto!r} (use one of "
                         f"{', '.join(_IP_PROTOCOLS + _OTHER_PROTOCOLS)})")
    host, colon, port = address.rpartition(":")
    if not colon or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"{what} {endpoint!r} needs a port number 0-65535 after the host ({form})")


def _zenoh_text(exc: BaseException) -> str:
    """Zenoh's error text without the Rust source locations it appends."""
    import re

    text = re.sub(r"\s+at\s+\S+\.rs:\d+\.?", "", str(exc))
    return " ".join(text.split())


def build_config(settings: ZenohSettings):
    """A ``zenoh.Config`` for ``settings`` (see the module doc for what overrides what)."""
    import zenoh

    if settings.config_file:
        path = Path(settings.config_file)
        if not path.is_file():
            raise FleetError(f"zenoh config file {str(path)!r} does not exist")
        try:
            config = zenoh.Config.from_file(str(path))
        except Exception as exc:  # zenoh raises its own ZError
            raise FleetError(f"zenoh config file {str(path)!r}: {_zenoh_text(exc)}") from None
        if settings.mode is not None:
            config.insert_json5("mode", json.dumps(settings.mode))
        if settings.listen:
            config.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
        if settings.lease_ms is not None:
            config.insert_json5("transport/link/tx/lease", str(int(settings.lease_ms)))
        if settings.keep_alive is not None:
            config.insert_json5("transport/link/tx/keep_alive", str(int(settings.keep_alive)))
    else:
        config = zenoh.Config()
        config.insert_json5("mode", json.dumps(settings.mode or DEFAULT_MODE))
        config.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
        config.insert_json5("listen/endpoints", json.dumps(list(settings.listen)))
        lease = DEFAULT_LEASE_MS if settings.lease_ms is None else settings.lease_ms
        keep_alive = DEFAULT_KEEP_ALIVE if settings.keep_alive is None else settings.keep_alive
        config.insert_json5("transport/link/tx/lease", str(int(lease)))
        config.insert_json5("transport/link/tx/keep_alive", str(int(keep_alive)))
        config.insert_json5("connect/retry", json.dumps(DEFAULT_RETRY))
    if settings.connect:
        config.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
    if settings.namespace is not None:
        config.insert_json5("namespace", json.dumps(settings.namespace))
    return config


@dataclass(frozen=True, kw_only=True)
class Effective:
    """What a built config says: mode, endpoints, lease (ms), namespace."""

    mode: str
    listen: tuple[str, ...]
    connect: tuple[str, ...]
    lease_ms: int | None
    namespace: str | None = None
    upstream: bool = field(init=False, default=False)

    def __post_init__(self) -> None:
        # Routers (or peers) to reach: the fleet is reached through them, not through us.
        object.__setattr__(self, "upstream", bool(self.connect) or self.mode == "client")


def _endpoints(value, mode: str) -> tuple[str, ...]:
    if isinstance(value, dict):  # per-mode defaults: {"router": [...], "peer": [...]}
        value = value.get(mode, [])
    return tuple(str(e) for e in (value or []))


def effective(settings: ZenohSettings) -> Effective:
    """Mode, endpoints and lease that a session opened with ``settings`` will use."""
    config = build_config(settings)

    def get(key):
        try:
            return json.loads(config.get_json(key))
        except Exception:
            return None

    mode = get("mode") or DEFAULT_MODE
    lease = get("transport/link/tx/lease")
    return Effective(mode=mode, listen=_endpoints(get("listen/endpoints"), mode),
                     connect=_endpoints(get("connect/endpoints"), mode),
                     lease_ms=int(lease) if lease is not None else None, namespace=get("namespace"))


def open_session(settings: ZenohSettings):
    """Open a Zenoh session; raises FleetError naming the endpoints if it fails (UnreachableError
    when no router it connects to answers)."""
    import zenoh

    try:
        session = zenoh.open(build_config(settings))
    except zenoh.ZError as exc:
        text = _zenoh_text(exc)
        cls = UnreachableError if "Unable to connect to any of" in text else FleetError
        raise cls(
            f"cannot open zenoh session (listen={list(settings.listen)}, connect={list(settings.connect)}"
            + (f", config {settings.config_file}" if settings.config_file else "") + f"): {text}"
        ) from None
    log.debug("zenoh session %s open (listen=%s connect=%s)", session.zid(), settings.listen, settings.connect)
    return session


def undeclare_all(handles) -> None:
    """Undeclare each of ``handles`` (subscribers, queryables, publishers, tokens), ignoring the
    errors of a session that may be closing."""
    for h in handles:
        try:
            h.undeclare()
        except Exception:  # the session may be closing
            pass


def free_tcp_port(host: str = "127.0.0.1") -> int:
    """A TCP port that was free a moment ago (bind to port 0 and release)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def loopback_endpoint(port: int | None = None) -> str:
    """``tcp/127.0.0.1:<port>``, with a fresh free port if none is given."""
    return f"tcp/127.0.0.1:{port if port is not None else free_tcp_port()}"


def port_is_free(port: int, host: str = "127.0.0.1") -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def coordinator_endpoint(port: int = DEFAULT_COORDINATOR_PORT) -> str:
    """Where a coordinator listens by default: ``port`` on loopback if it is free (so ``mtusp
    status`` finds it without being told), else any free loopback port (a second coordinator
    on the same host does not clash)."""
    return loopback_endpoint(port) if port_is_free(port) else loopback_endpoint()


def start_router(listen: str = "tcp/0.0.0.0:7447", *, config_file: str | None = None):
    """Run a Zenoh router inside this Python process (where no ``zenohd`` exists).

    Returns the session; the router lives until it is closed. Fleet processes
    on other machines reach it with ``connect/endpoints`` in their config.
    ``python -m fleet.router`` runs one as a process of its own.
    """
    return open_session(ZenohSettings(listen=(listen,) if listen else (), mode="router", config_file=config_file))


def add_zenoh_arguments(parser, listen_help: str | None = None) -> None:
    """The ``--zenoh-*`` flags every fleet process takes (``run``, ``status``, the bridge)."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--zenoh-connect", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable; overrides the config file's)")
    g.add_argument("--zenoh-listen", action="append", default=[], metavar="ENDPOINT",
                   help=listen_help or "endpoint to listen on (repeatable; overrides the config file's)")
    g.add_argument("--zenoh-config", metavar="FILE.json5",
                   help="a Zenoh config file (routers in connect/endpoints, TLS, user/password ...)")
    g.add_argument("--zenoh-mode", choices=("peer", "client"), default=None,
                   help="peer or client (default: the config file's, else peer)")
    g.add_argument("--zenoh-lease-ms", type=int, default=None, metavar="MS",
                   help=f"link lease: a silent peer is dropped after this long (default: the config "
                        f"file's, else {DEFAULT_LEASE_MS})")
    g.add_argument("--zenoh-keep-alive", type=int, default=None, metavar="N",
                   help=f"keep-alive messages per lease (default: the config file's, else {DEFAULT_KEEP_ALIVE})")
    g.add_argument("--namespace", default=None, metavar="NS",
                   help="Zenoh namespace: every key travels as NS/<key>, keeping fleets on one router apart")


def settings_from_args(args) -> ZenohSettings:
    """:class:`ZenohSettings` from the flags of :func:`add_zenoh_arguments`."""
    return ZenohSettings(listen=tuple(args.zenoh_listen), connect=tuple(args.zenoh_connect),
                         config_file=args.zenoh_config, lease_ms=args.zenoh_lease_ms,
                         keep_alive=getattr(args, "zenoh_keep_alive", None), mode=getattr(args, "zenoh_mode", None),
                         namespace=getattr(args, "namespace", None))

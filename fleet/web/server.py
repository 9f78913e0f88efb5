"""The live web page's server: HTTP and Server-Sent Events over the standard library.

- ``GET /`` (``/app.js``, ``/app.css``): the page (``fleet/web/static/``).
- ``GET /stream``: a Server-Sent Events stream: one ``snapshot`` event (:func:`fleet.livewire.snapshot_json`),
  then a ``delta`` event at each tick that changed something (:func:`fleet.livewire.delta_json`), at
  ``hz`` at the most. A viewer too slow to keep up gets a fresh snapshot instead of the deltas it missed.
- ``GET /state``: the snapshot as one JSON document (scripts, tests).
- ``GET /replay``, ``POST /replay``: a replay's bar (``replay``, :class:`fleet.logplay.LogPlayer`: its
  ``status()``, and ``control(request)`` with ``{"play", "speed", "seek_s"}``); its status also goes
  to every viewer as a ``replay`` event at each tick. Without ``replay``: 404.
- ``POST /command``: an operator's fleet command (:class:`fleet.operator.OperatorCommand`'s JSON) handed
  to ``command`` (a call of :func:`fleet.operator.send_operator_command`); the answer is the
  :class:`fleet.operator.OperatorReply`'s JSON. Without ``command`` (a replay): 503.

:class:`LiveWebServer` ticks the :class:`fleet.livestate.LiveState` itself (one ticker, however many
viewers); each delta is encoded once and queued to every viewer.
"""

from __future__ import annotations

import logging
import queue
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Callable

from fleet.livestate import LiveState
from fleet.livewire import delta_json, encode, snapshot_json

__all__ = ["LiveWebServer", "parse_address", "DEFAULT_HOST"]

log = logging.getLogger(__name__)

DEFAULT_HOST = "127.0.0.1"
_STATIC = {"/": ("index.html", "text/html; charset=utf-8"), "/index.html": ("index.html", "text/html; charset=utf-8"),
           "/app.js": ("app.js", "text/javascript; charset=utf-8"), "/app.css": ("app.css", "text/css; charset=utf-8")}
_QUEUE = 64          # deltas a viewer may lag behind before it is sent a snapshot instead
_KEEPALIVE_S = 10.0  # an SSE comment this often, so a dead viewer is noticed


def parse_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port); loopback without a host. ValueError naming what is wrong."""
    host, _, port = str(text).rpartition(":")
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"--web {text!r}: [HOST:]PORT expected (e.g. 8770 or 0.0.0.0:8770)") from None
    if not 0 <= number <= 65535:
        raise ValueError(f"--web {text!r}: port {number} is not in 0..65535")
    return (host.strip("[]") or DEFAULT_HOST), number


class _Viewer:
    def __init__(self) -> None:
        self.queue: queue.Queue[tuple[int | None, bytes] | None] = queue.Queue(maxsize=_QUEUE)
        self.overflowed = False

    def put(self, item: tuple[int, bytes] | None) -> None:
        try:
            self.queue.put_nowait(item)
        except queue.Full:
            self.overflowed = True


class LiveWebServer:
    """Serves ``live`` on ``host:port`` (port 0: a free one, :attr:`port` after :meth:`start`)."""

    def __init__(self, live: LiveState, host: str = DEFAULT_HOST, port: int = 0, hz: float = 5.0,
                 command: Callable | None = None, replay=None) -> None:
        if not hz > 0:
            raise ValueError(f"hz {hz!r} must be > 0")
        self.live = live
        self.hz = float(hz)
        self.command = command
        self.replay = replay
        self._viewers: set[_Viewer] = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._httpd = ThreadingHTTPServer((host, port), _handler(self))
        self._httpd.daemon_threads = True
        self._threads: list[threading.Thread] = []
        self._unsubscribe = live.subscribe(self._fan_out)

    @property
    def host(self) -> str:
        return self._httpd.server_address[0]

    @property
    def port(self) -> int:
        return self._httpd.server_address[1]

    @property
    def url(self) -> str:
        host = self.host if self.host not in ("0.0.0.0", "::") else DEFAULT_HOST
        return f"http://{host}:{self.port}/"

    @property
    def viewers(self) -> int:
        with self._lock:
            return len(self._viewers)

    def start(self) -> "LiveWebServer":
        for name, target in (("live-web", self._httpd.serve_forever), ("live-tick", self._tick)):
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def close(self) -> None:
        self._stop.set()
        self._unsubscribe()
        with self._lock:
            for v in self._viewers:
                v.put(None)
        self._httpd.shutdown()
        self._httpd.server_close()
        for t in self._threads:
            t.join(timeout=2.0)

    def __enter__(self) -> "LiveWebServer":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def _tick(self) -> None:
        period = 1.0 / self.hz
        while not self._stop.wait(period):
            try:
                self.live.tick()
                if self.replay is not None:
                    self._to_all(None, b"event: replay\ndata: " + encode(self.replay.status()) + b"\n\n")
            except Exception:  # the page must not take the run down
                log.exception("live state tick failed")

    def _fan_out(self, delta) -> None:
        if delta.reset:   # started again: every viewer from a new snapshot
            with self._lock:
                for v in self._viewers:
                    v.overflowed = True
            self._to_all(delta.seq, b"")
        else:
            self._to_all(delta.seq, b"event: delta\ndata: " + encode(delta_json(delta)) + b"\n\n")

    def _to_all(self, seq: int | None, data: bytes) -> None:
        """``data`` queued to every viewer; ``seq`` None: written whatever the viewer's sequence."""
        with self._lock:
            viewers = list(self._viewers)
        for v in viewers:
            v.put((seq, data))

    def snapshot_event(self) -> tuple[int, bytes]:
        snap = self.live.snapshot()
        return snap.seq, b"event: snapshot\ndata: " + encode(snapshot_json(snap)) + b"\n\n"

    def stream(self, write: Callable[[bytes], None]) -> None:
        """Write the SSE stream of one viewer until it goes or the server closes."""
        viewer = _Viewer()
        with self._lock:
            self._viewers.add(viewer)
        try:
            seq, data = self.snapshot_event()
            write(b"retry: 1000\n\n" + data)
            while not self._stop.is_set():
                try:
                    item = viewer.queue.get(timeout=_KEEPALIVE_S)
                except queue.Empty:
                    write(b": keep-alive\n\n")
                    continue
                if item is None:
                    return
                if viewer.overflowed:   # it missed deltas: start it again from a snapshot
                    viewer.overflowed = False
                    while not viewer.queue.empty():
                        viewer.queue.get_nowait()
                    seq, data = self.snapshot_event()
                    write(data)
                elif item[0] is None:
                    write(item[1])
                elif item[0] > seq:
                    seq = item[0]
                    write(item[1])
        finally:
            with self._lock:
                self._viewers.discard(viewer)


class _Handler(BaseHTTPRequestHandler):
    """The page's HTTP requests, answered from the LiveWebServer ``web`` (set per server by _handler)."""

    web: "LiveWebServer"

    protocol_version = "HTTP/1.1"

    def log_message(self, fmt, *args) -> None:
        log.debug("web %s: " + fmt, self.client_address[0], *args)

    def do_GET(self) -> None:
        path = self.path.split("?", 1)[0]
        if path in _STATIC:
            name, kind = _STATIC[path]
            self._send(HTTPStatus.OK, kind, resources.files("fleet.web").joinpath("static", name).read_bytes())
        elif path == "/state":
            self._send(HTTPStatus.OK, "application/json", encode(snapshot_json(self.web.live.snapshot())))
        elif path == "/stream":
            self._stream()
        elif path == "/replay" and self.web.replay is not None:
            self._send(HTTPStatus.OK, "application/json", encode(self.web.replay.status()))
        elif path == "/favicon.ico":
            self._send(HTTPStatus.NO_CONTENT, "image/x-icon", b"")
        else:
            self._send(HTTPStatus.NOT_FOUND, "text/plain", f"no {path} here\n".encode())

    def do_POST(self) -> None:
        from fleet.errors import RecordError
        from fleet.operator import OperatorCommand, OperatorReply

        if self.path == "/replay" and self.web.replay is not None:
            return self._replay()
        if self.path != "/command":
            return self._send(HTTPStatus.NOT_FOUND, "text/plain", f"no {self.path} here\n".encode())
        body = self.rfile.read(int(self.headers.get("Content-Length") or 0))
        if self.web.command is None:
            reply = OperatorReply(False, "no fleet commands here: this page shows a replay")
            return self._send(HTTPStatus.SERVICE_UNAVAILABLE, "application/json", reply.to_json())
        try:
            cmd = OperatorCommand.from_json(body)
        except (RecordError, ValueError) as exc:
            return self._send(HTTPStatus.BAD_REQUEST, "application/json", OperatorReply(False, str(exc)).to_json())
        self._send(HTTPStatus.OK, "application/json", self.web.command(cmd).to_json())

    def _replay(self) -> None:
        import json

        try:
            request = json.loads(self.rfile.read(int(self.headers.get("Content-Length") or 0)) or b"{}")
            if not isinstance(request, dict):
                raise ValueError("a JSON object expected")
            self._send(HTTPStatus.OK, "application/json", encode(self.web.replay.control(request)))
        except (ValueError, TypeError) as exc:
            self._send(HTTPStatus.BAD_REQUEST, "application/json", encode({"error": str(exc)}))

    def _send(self, status: HTTPStatus, kind: str, body: bytes) -> None:
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _stream(self) -> None:
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        self.close_connection = True

        def write(data: bytes) -> None:
            self.wfile.write(data)
            self.wfile.flush()
        try:
            self.web.stream(write)
        except (BrokenPipeError, ConnectionResetError, OSError):
            pass   # the viewer went


def _handler(server: LiveWebServer) -> type[BaseHTTPRequestHandler]:
    """A request handler class bound to this live web server."""
    return type("Handler", (_Handler,), {"web": server})

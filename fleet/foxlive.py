"""A live Foxglove WebSocket server (the Foxglove SDK's, ``foxglove-sdk``) publishing the live layers.

:class:`FoxgloveLive` is a :class:`fleet.layerfeed.LayerSink`: every layer message it is given goes
out on a JSON channel of its topic with the layer's JSON Schema (``foxglove.Grid``,
``foxglove.SceneUpdate``, ``foxglove.PoseInFrame``, ``foxglove.FrameTransform``, ``foxglove.Log``),
the same bytes the run log holds. A client that subscribes to a topic is sent the feed's latched
messages of it at once (the map, the seen cells, the routes, each rover's body), so a Foxglove
opened mid-run shows the scene as it stands. Every layer topic (each vehicle's pose topic for
the ``vehicles`` given) is advertised when the server starts: the SDK (0.30) may answer a client
that subscribes at once to a channel created while it is connected with "unknown channel" (seen
in about 1 of 10 channels so made), so a channel made later (a vehicle not named) can be missed by
a client already connected until it reconnects. The server has a context of its own (nothing goes to
the SDK's global context or its MCAP sinks) and serves on loopback unless told otherwise.
"""

from __future__ import annotations

import json
import logging
import threading

from fleet.errors import FleetError
from fleet.layerfeed import LayerFeed
from mission_io.mcaplog.layers import LayerMessage, layer_channels

log = logging.getLogger(__name__)

DEFAULT_PORT = 8765
"""Foxglove's usual port for a live WebSocket connection."""


class FoxgloveLiveError(FleetError):
    """The live Foxglove server cannot start (the SDK missing, the port taken)."""


class _Listener:
    """The SDK's ServerListener: a new subscription gets the latched messages of its topic."""

    def __init__(self, owner: "FoxgloveLive") -> None:
        self.owner = owner

    def on_subscribe(self, client, channel) -> None:
        self.owner.resend_latched(channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        pass


class FoxgloveLive:
    """The live server of ``feed``'s layers on ``host:port`` (0: a free port; see :attr:`port`)."""

    def __init__(self, feed: LayerFeed, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                 name: str = "mtusp", vehicles: tuple[str, ...] = ()) -> None:
        try:
            import foxglove
        except ImportError:
            raise FoxgloveLiveError("the live Foxglove server needs the foxglove-sdk package "
                                    "(pip install foxglove-sdk)") from None
        self._foxglove = foxglove
        self.feed = feed
        self.host = host
        self._context = foxglove.Context()
        self._channels: dict[str, object] = {}
        self._lock = threading.Lock()
        try:
            self.server = foxglove.start_server(name=name, host=host, port=int(port), context=self._context,
                                                server_listener=_Listener(self))
        except (RuntimeError, OSError, ValueError) as exc:
            raise FoxgloveLiveError(f"cannot serve Foxglove on {host}:{port}: {exc}") from None
        self.port = int(self.server.port)
        for topic, schema in layer_channels(vehicles).items():
            self._channel(LayerMessage(topic, schema, {}))
        feed.add_sink(self)

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def layer(self, layer: LayerMessage, t_ns: int | None = None) -> None:
        """Publish one layer message to every subscribed client (a LayerSink)."""
        channel = self._channel(layer)
        channel.log(json.dumps(layer.message, separators=(",", ":")).encode(), log_time=t_ns)

    def resend_latched(self, topic: str) -> None:
        """The feed's latched messages of ``topic`` again (a client has just subscribed)."""
        for msg, t in self.feed.latched():
            if msg.topic == topic:
                self.layer(msg, t)

    def close(self) -> None:
        """Stop serving (idempotent)."""
        server, self.server = self.server, None
        if server is not None:
            server.stop()

    def _channel(self, layer: LayerMessage):
        with self._lock:
            ch = self._channels.get(layer.topic)
            if ch is None:
                ch = self._foxglove.Channel(layer.topic, schema=dict(layer.schema), context=self._context)
                self._channels[layer.topic] = ch
            return ch


class FoxgloveView:
    """A live state (``fleet.livestate.LiveState``) served to Foxglove: its layers (:mod:`fleet.livelayers`)
    on a :class:`FoxgloveLive` server, the state ticked at ``tick_hz`` on a thread of its own (a second
    viewer's ticks, the web page's, only hand the deltas out sooner)."""

    def __init__(self, state, host: str = "127.0.0.1", port: int = DEFAULT_PORT, tick_hz: float = 5.0,
                 seen_period_s: float = 1.0, vehicles: tuple[str, ...] = ()) -> None:
        from fleet.livelayers import LiveLayers

        if not tick_hz > 0:
            raise FoxgloveLiveError(f"tick_hz={tick_hz!r} not understood: > 0 expected")
        self.state = state
        self.feed = LayerFeed(state.area, seen_period_s=seen_period_s)
        self.server = FoxgloveLive(self.feed, host, port, vehicles=vehicles)
        self.layers = LiveLayers(state, self.feed)
        self.layers.start()
        self._period_s = 1.0 / tick_hz
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._tick, name="foxglove-tick", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return self.server.url

    def _tick(self) -> None:
        while not self._stop.wait(self._period_s):
            try:
                self.state.tick()
            except Exception:   # a viewer must never stop: log and tick on
                log.exception("live state tick failed")

    def close(self) -> None:
        """Tick once more (the finished run's last delta), then stop serving. Idempotent."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(5.0)
        self.state.tick()
        self.layers.stop()
        self.server.close()

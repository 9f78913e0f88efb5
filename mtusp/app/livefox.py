"""``--foxglove [PORT]`` of ``mtusp run`` and ``mtusp demo``: the run live in Foxglove.

:class:`LiveFoxglove` attaches to a :class:`mtusp.app.launch.Survey` once its coordinator listens: a
Zenoh session of its own (the bridges' settings; or the web page's, with ``--web``), fed into a :class:`fleet.livestate.LiveState` by
the reader ``mtusp status`` uses (:mod:`fleet.viewfeed`), served as Foxglove layers by the Foxglove
SDK's WebSocket server on loopback (:class:`fleet.foxlive.FoxgloveView`). The URL is printed; open
it in Foxglove (Open connection, Foxglove WebSocket) with the layout ``docs/foxglove-layout.json``.
"""

from __future__ import annotations

import argparse

from mtusp.app.errors import CliError

DEFAULT_PORT = 8765
"""Foxglove's usual WebSocket port, where ``--foxglove`` alone serves (a free port when it is taken)."""
HOST = "127.0.0.1"


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a TCP port (0..65535; 0: any free port)")
    return port


def add_foxglove_arguments(p) -> None:
    p.add_argument("--foxglove", nargs="?", const=None, default=False, type=_port, metavar="PORT",
                   help=f"serve the run live to Foxglove (map and seen-cells grids, rovers, routes, poses, events) "
                        f"on ws://{HOST}:PORT (--foxglove alone: port {DEFAULT_PORT}); open it in Foxglove with "
                        "the layout docs/foxglove-layout.json")


class LiveFoxglove:
    """The live Foxglove view of one run; ``port`` is ``--foxglove``'s value (None: the default)."""

    def __init__(self, port: int | None) -> None:
        self.port = DEFAULT_PORT if port is None else port
        self.fallback = port is None
        self.feed = None
        self.view = None

    def attach(self, survey, state=None) -> str:
        """Serve ``survey``'s run (its coordinator opened here if it is not yet); returns the URL.
        ``state``: the live state another viewer reads (the web page's), else one of its own."""
        import atexit

        from fleet.foxlive import FoxgloveLiveError, FoxgloveView
        from fleet.livestate import LiveState
        from fleet.viewfeed import Feed
        from mtusp.app.eventlines import event_line

        survey.coordinator.open()
        atexit.register(self.close)   # a run that ends on an error closes the session all the same
        if state is None:
            state = LiveState(survey.area, describe=event_line, bearing_deg=survey.frame.bearing_deg)
            self.feed = Feed(survey.bridge_zenoh(), state)
        ids = tuple(survey.coordinator.vehicle_ids)
        try:
            self.view = FoxgloveView(state, HOST, self.port, vehicles=ids)
        except FoxgloveLiveError as exc:
            if not self.fallback:
                raise CliError(f"--foxglove {self.port}: {exc}") from None
            self.view = FoxgloveView(state, HOST, 0, vehicles=ids)
        print(f"foxglove: live on {self.view.url} (Foxglove: Open connection > Foxglove WebSocket; "
              "layout docs/foxglove-layout.json)", flush=True)
        return self.view.url

    def close(self) -> None:
        if self.view is not None:
            self.view.close()
            self.view = None
        if self.feed is not None:
            self.feed.close()
            self.feed = None

"""``--web [HOST:]PORT`` of ``mtusp run`` and ``mtusp demo``: the run's live web page.

:class:`LiveWeb` attaches to a :class:`mtusp.app.launch.Survey` once its coordinator listens: a Zenoh
session of its own (the bridges' settings, :meth:`Survey.bridge_zenoh`), fed into a
:class:`fleet.livestate.LiveState` by the reader ``mtusp status`` uses (:mod:`fleet.viewfeed`),
served by :class:`fleet.web.server.LiveWebServer`; the page's buttons go to the coordinator as
``mtusp fleet`` sends them (:func:`fleet.operator.send_operator_command`). The URL is printed.
With ``--web-stay`` the page is served on after the run until Ctrl-C (the finished run stays viewable).
"""

from __future__ import annotations

import time

from mtusp.app.errors import CliError

DEFAULT_PORT = 8770
"""Where ``--web`` alone serves (on loopback); a free port when it is taken (8765 is Foxglove's, `--foxglove`)."""


def add_web_arguments(p) -> None:
    p.add_argument("--web", nargs="?", const="", default=None, metavar="[HOST:]PORT",
                   help=f"serve the live web page of the run (map, seen cells, rovers, routes, events, fleet "
                        f"commands) on HOST:PORT (HOST default 127.0.0.1; --web alone: port {DEFAULT_PORT}); "
                        "the URL is printed")
    p.add_argument("--web-stay", action="store_true",
                   help="with --web: keep serving the page after the run until Ctrl-C")


class LiveWeb:
    """The live page of one run; ``address`` is ``--web``'s value ('' for the default)."""

    def __init__(self, address: str, stay: bool = False) -> None:
        from fleet.web.server import parse_address

        try:
            self.host, self.port = parse_address(address) if address else ("127.0.0.1", DEFAULT_PORT)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        self.fallback = not address
        self.stay = stay
        self.feed = None
        self.server = None
        self.live = None
        """The run's ``fleet.livestate.LiveState`` once attached (``--foxglove`` reads it too)."""

    def attach(self, survey) -> str:
        """Serve ``survey``'s run (its coordinator opened here if it is not yet); returns the URL."""
        from fleet.livestate import LiveState
        from fleet.operator import send_operator_command
        from fleet.viewfeed import Feed
        from mtusp.app.eventlines import event_line

        import atexit

        survey.coordinator.open()
        atexit.register(self.close)   # a run that ends on an error closes the page's session all the same
        self.live = live = LiveState(survey.area, describe=event_line, bearing_deg=survey.frame.bearing_deg)
        self.feed = feed = Feed(survey.bridge_zenoh(), live)

        def command(cmd):
            return send_operator_command(feed.session, cmd, timeout_s=10.0)
        self.server = self.serve(live, command=command).start()
        print(f"web: live view on {self.server.url}", flush=True)
        return self.server.url

    def serve(self, live, **kw):
        """A :class:`fleet.web.server.LiveWebServer` of ``live`` bound where ``--web`` said (a free port
        when the default one is taken); not started."""
        from fleet.web.server import LiveWebServer

        try:
            return LiveWebServer(live, self.host, self.port, **kw)
        except OSError as exc:
            if not self.fallback:
                raise CliError(f"--web {self.host}:{self.port}: cannot serve there: {exc.strerror or exc}") from None
            return LiveWebServer(live, self.host, 0, **kw)

    def finish(self) -> None:
        """After the run: with ``stay``, serve on until Ctrl-C; then close."""
        try:
            if self.stay and self.server is not None:
                print(f"web: the finished run stays on {self.server.url} (Ctrl-C to quit)", flush=True)
                while True:
                    time.sleep(3600)
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self) -> None:
        if self.server is not None:
            self.server.close()
            self.server = None
        if self.feed is not None:
            self.feed.close()
            self.feed = None

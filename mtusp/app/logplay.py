"""``mtusp log play RUN.mcap --web [HOST:]PORT``: a recorded run replayed into the live web page, at a
chosen speed, with a time slider (:class:`fleet.logplay.LogPlayer` into
:class:`fleet.web.server.LiveWebServer`; no Zenoh, no fleet commands). Serves until Ctrl-C."""

from __future__ import annotations

import time


def register_play(sub) -> None:
    """The ``play`` subcommand of ``mtusp log``."""
    play = sub.add_parser("play", help="replay a run log into the live web page (speed, time slider)",
                          description="Replay RUN.mcap's statuses, plans and events into the live web page "
                                      "(the page of `mtusp run --web`), with a play/pause button, a speed and a "
                                      "time slider; serves until Ctrl-C.")
    play.add_argument("log", metavar="RUN.mcap")
    play.add_argument("--web", nargs="?", const="", default="", metavar="[HOST:]PORT",
                      help="where to serve the page (HOST default 127.0.0.1; default port 8770, a free one if taken)")
    play.add_argument("--speed", type=float, default=1.0, metavar="X", help="recorded seconds per second (default 1)")
    play.add_argument("--paused", action="store_true", help="start paused at the beginning")
    play.set_defaults(func=run_play)


def run_play(args) -> int:
    from fleet.logplay import LogPlayer
    from mtusp.app.eventlines import event_line
    from mtusp.app.liveweb import LiveWeb

    where = LiveWeb(args.web)   # the address, as --web of a run takes it
    player = LogPlayer(args.log, speed=args.speed, describe=event_line)
    player.playing = not args.paused
    server = where.serve(player.live, replay=player)
    with server, _started(player):
        print(f"log play: {args.log}, {player.span_s:.1f} s recorded, {len(player.messages)} messages, "
              f"speed {player.speed:g}x", flush=True)
        print(f"web: live view on {server.url} (Ctrl-C to quit)", flush=True)
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            return 0


class _started:
    def __init__(self, player) -> None:
        self.player = player

    def __enter__(self):
        return self.player.start()

    def __exit__(self, *exc) -> None:
        self.player.close()

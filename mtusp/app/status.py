"""``mtusp status``: a live view of a running fleet, read from Zenoh.

Every vehicle that publishes ``mtusp/fleet/<vehicle>/status`` gets one row: its state (ok,
STALE autopilot, STALE bridge, LOST), mode, armed, how old the autopilot's last heartbeat is,
GPS fix and satellites, battery voltage and percent, the mission item it drives to, its
progress through the current plan, when its bridge was last heard, and its liveliness token.
Rovers lost before the viewer joined come from the coordinator's roster
(:mod:`fleet.roster`) and stay listed as LOST with since when. Works against
``mtusp demo``, ``mtusp run`` and ``mtusp replay`` (they all publish the same keys). In a
terminal the table refreshes in place; ``--once`` prints one table and exits (for scripts).
"""

from __future__ import annotations

import logging
import sys
import time

from fleet.viewfeed import subscribe
from mtusp.app.fleetview import FleetView

__all__ = ["FleetView", "coordinator_settings", "register", "run"]


log = logging.getLogger(__name__)


def register(sub) -> None:
    from fleet.zconfig import add_zenoh_arguments

    p = sub.add_parser("status", help="live view of a running fleet (state, autopilot heartbeat, GPS, battery, progress)",
                       description="Show every vehicle of a running fleet on Zenoh: state (ok, STALE autopilot, "
                                   "STALE bridge, LOST with since when), mode, armed, the autopilot's heartbeat "
                                   "age, GPS fix and satellites, battery voltage and percent, mission item, "
                                   "progress through its plan, when its bridge was last heard. Connects to "
                                   "tcp/127.0.0.1:37447 (where `mtusp run` listens) unless told otherwise; "
                                   "`mtusp demo` prints the endpoint to use. In a terminal, keys command the "
                                   "fleet as `mtusp fleet` does: p pause, r resume, h home, a abort (y confirms), "
                                   "for the selected vehicle (1-9: the table's rows, 0 all, Tab next) or all; q quits.")
    p.add_argument("--once", action="store_true",
                   help="wait --wait seconds for status, print one table and exit (1 if no vehicle was heard)")
    p.add_argument("--wait", type=float, default=3.0, metavar="S",
                   help="with --once: how long to listen before printing (default 3)")
    p.add_argument("--interval", type=float, default=0.5, metavar="S", help="refresh period (default 0.5)")
    p.add_argument("--stale-after", type=float, default=2.0, metavar="S",
                   help="a bridge not heard, or an autopilot heartbeat older than this, is shown as stale (default 2)")
    add_zenoh_arguments(p)
    p.set_defaults(func=run)


def coordinator_settings(args):
    """The Zenoh settings of the flags; with no endpoint nor config file given, connect to where
    ``mtusp run`` listens by default (tcp/127.0.0.1:37447). For the commands that talk to a running
    coordinator (``mtusp status``, ``mtusp fleet``)."""
    from fleet.zconfig import DEFAULT_COORDINATOR_PORT, ZenohSettings, settings_from_args

    settings = settings_from_args(args)
    if not settings.connect and not settings.listen and not settings.config_file:
        settings = ZenohSettings(connect=(f"tcp/127.0.0.1:{DEFAULT_COORDINATOR_PORT}",), lease_ms=settings.lease_ms,
                                 mode=settings.mode, namespace=settings.namespace)
    return settings


def run(args) -> int:
    from fleet.zconfig import open_session

    for name in ("wait", "interval", "stale_after"):
        value = getattr(args, name)
        if not (value > 0) or value == float("inf"):
            raise ValueError(f"--{name.replace('_', '-')} {value:g} must be a positive number of seconds")
    session = open_session(coordinator_settings(args))
    view = FleetView()
    try:
        subscribe(session, view)
        if args.once:
            time.sleep(args.wait)
            print("\n".join(view.table(args.stale_after)))
            return 0 if view.rows or view.lost else 1
        from mtusp.app.statuskeys import keys_usable

        if keys_usable():
            return _live_with_keys(session, view, args)
        tty = sys.stdout.isatty()
        while True:
            lines = view.table(args.stale_after)
            if tty:
                sys.stdout.write("\x1b[H\x1b[2J" + "\n".join(lines) + "\n(Ctrl-C to quit)\n")
            else:
                sys.stdout.write("\n".join(lines) + "\n\n")
            sys.stdout.flush()
            time.sleep(args.interval)
    except KeyboardInterrupt:
        return 0
    finally:
        session.close()


def _live_with_keys(session, view: FleetView, args) -> int:
    """The table refreshed in place, and the operator's keys (:mod:`mtusp.app.statuskeys`) read
    between refreshes; ``q`` (or Ctrl-C) quits."""
    from fleet.operator import send_operator_command
    from mtusp.app.statuskeys import QUIT, KeyDesk, cbreak, read_keys

    desk = KeyDesk(lambda command: send_operator_command(session, command, timeout_s=10.0))
    fd = sys.stdin.fileno()
    with cbreak(fd):
        while True:
            vehicles = view.vehicles()
            lines = view.table(args.stale_after) + desk.lines(vehicles)
            sys.stdout.write("\x1b[H\x1b[2J" + "\n".join(lines) + "\n")
            sys.stdout.flush()
            for key in read_keys(fd, args.interval):
                if key == QUIT:
                    return 0
                desk.press(key, vehicles)

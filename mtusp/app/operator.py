"""``mtusp fleet pause|resume|home|abort [VEHICLE...]``, ``close``, ``open``: the operator's commands to a running fleet,
answered by its coordinator (:mod:`fleet.operator`); one line back, exit 1 when it was not done."""

from __future__ import annotations

import sys

ACTIONS = {"pause": "hold the rovers where they stand (all, or those named), their missions kept",
           "resume": "let paused rovers drive on with their missions",
           "home": "send rovers home (RTL); their unseen work is replanned for the others",
           "abort": "hold every rover and end the run (outcome aborted)",
           "close": "close an area (X0,Y0,X1,Y1 or --polygon FILE, map metres): an obstacle for planning, the "
                    "unseen work replanned for every rover",
           "open": "open a closed area again (its id, e.g. area1): replanned again"}


def register(sub) -> None:
    from fleet.zconfig import add_zenoh_arguments

    p = sub.add_parser("fleet", help="command a running fleet: pause, resume, home, abort, close or open an area",
                       description="Send a command to the coordinator of a running `mtusp run` or `mtusp demo` "
                                   "over Zenoh and print its one-line answer.")
    actions = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    for name, text in ACTIONS.items():
        a = actions.add_parser(name, help=text, description=text)
        if name == "close":
            a.add_argument("box", nargs="?", metavar="X0,Y0,X1,Y1", help="a rectangle in map metres")
            a.add_argument("--polygon", metavar="FILE", help="a keep-out file (docs/fences.md) in map metres: its zone")
        elif name == "open":
            a.add_argument("area_id", metavar="ID", help="the id `mtusp fleet close` answered (area1, ...)")
        elif name != "abort":
            a.add_argument("vehicles", nargs="*", metavar="VEHICLE", help="rovers meant (default: every rover)")
        a.add_argument("--timeout", type=float, default=10.0, metavar="S",
                       help="how long to wait for the coordinator's answer (default 10)")
        add_zenoh_arguments(a)
        a.set_defaults(func=run, vehicles=getattr(a, "vehicles", None))


def run(args) -> int:
    from fleet.operator import OperatorCommand, send_operator_command
    from fleet.zconfig import open_session
    from mtusp.app.status import coordinator_settings

    if not args.timeout > 0:
        raise ValueError(f"--timeout {args.timeout:g} must be a positive number of seconds")
    cmd = OperatorCommand(args.action, tuple(getattr(args, "vehicles", None) or ()), _polygon(args),
                          getattr(args, "area_id", "") or "")
    session = open_session(coordinator_settings(args))
    try:
        reply = send_operator_command(session, cmd, timeout_s=args.timeout)
    finally:
        session.close()
    if reply.ok:
        print(reply.message)
        return 0
    print(f"mtusp fleet {args.action}: {reply.message}", file=sys.stderr)
    return 1


def _polygon(args) -> tuple:
    """``close``'s area: the X0,Y0,X1,Y1 rectangle or the one zone of ``--polygon FILE``."""
    from mtusp.app.errors import CliError

    if args.action != "close":
        return ()
    if bool(args.box) == bool(args.polygon):
        raise CliError("mtusp fleet close: give X0,Y0,X1,Y1 or --polygon FILE (one of them)")
    if args.polygon:
        from mission_io.keepout_file import read_keep_out

        zones = read_keep_out(args.polygon).zones
        if len(zones) != 1 or zones[0].is_circle:
            raise CliError(f"--polygon {args.polygon}: one polygon zone is needed, the file has {len(zones)} zone(s)")
        return zones[0].polygon_m
    try:
        x0, y0, x1, y1 = (float(v) for v in args.box.split(","))
    except ValueError:
        raise CliError(f"mtusp fleet close: {args.box!r} is not X0,Y0,X1,Y1 (map metres)") from None
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))

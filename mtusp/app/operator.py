"""``mtusp fleet pause|resume|home|abort [VEHICLE...]``: the operator's commands to a running fleet,
answered by its coordinator (:mod:`fleet.operator`); one line back, exit 1 when it was not done."""

from __future__ import annotations

import sys

ACTIONS = {"pause": "hold the rovers where they stand (all, or those named), their missions kept",
           "resume": "let paused rovers drive on with their missions",
           "home": "send rovers home (RTL); their unseen work is replanned for the others",
           "abort": "hold every rover and end the run (outcome aborted)"}


def register(sub) -> None:
    from fleet.zconfig import add_zenoh_arguments

    p = sub.add_parser("fleet", help="command a running fleet: pause, resume, home, abort",
                       description="Send a command to the coordinator of a running `mtusp run` or `mtusp demo` "
                                   "over Zenoh and print its one-line answer.")
    actions = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    for name, text in ACTIONS.items():
        a = actions.add_parser(name, help=text, description=text)
        if name != "abort":
            a.add_argument("vehicles", nargs="*", metavar="VEHICLE", help="rovers meant (default: every rover)")
        a.add_argument("--timeout", type=float, default=10.0, metavar="S",
                       help="how long to wait for the coordinator's answer (default 10)")
        add_zenoh_arguments(a)
        a.set_defaults(func=run, vehicles=getattr(a, "vehicles", None))


def run(args) -> int:
    from fleet.operator import OperatorCommand, send_operator_command
    from fleet.zconfig import ZenohSettings, open_session, settings_from_args

    if not args.timeout > 0:
        raise ValueError(f"--timeout {args.timeout:g} must be a positive number of seconds")
    cmd = OperatorCommand(args.action, tuple(getattr(args, "vehicles", None) or ()))
    settings = settings_from_args(args)
    if not settings.connect and not settings.listen and not settings.config_file:
        settings = ZenohSettings(connect=("tcp/127.0.0.1:37447",), lease_ms=settings.lease_ms,
                                 mode=settings.mode, namespace=settings.namespace)
    session = open_session(settings)
    try:
        reply = send_operator_command(session, cmd, timeout_s=args.timeout)
    finally:
        session.close()
    if reply.ok:
        print(reply.message)
        return 0
    print(f"mtusp fleet {args.action}: {reply.message}", file=sys.stderr)
    return 1

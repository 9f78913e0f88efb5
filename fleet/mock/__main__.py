"""``python -m fleet.mock``: run one rover process (what :class:`MockFleet` starts).

The signing key, if any, comes hex-encoded in the environment variable
``MTUSP_MOCK_SIGNING_KEY`` so it does not show in the process list.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys

from fleet.mock.errors import MockSpecError
from fleet.mock.spec import KEY_ENV, RoverSpec


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fleet.mock", description=__doc__)
    parser.add_argument("--spec", action="append", required=True,
                        help="a RoverSpec as JSON; repeat to share the port between rovers")
    parser.add_argument("--transport", choices=("udp", "tcp", "serial"), default="udp",
                        help="serial: see --serial")
    parser.add_argument("--serial", metavar="DEVICE|pty", default=None,
                        help="serve a serial line instead of a port: a device (e.g. one end of a socat pty pair) "
                             "or 'pty' for a pseudo-terminal whose other end is printed on the ready line")
    parser.add_argument("--baud", type=int, default=57600, help="serial baud rate (default 57600)")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=0, help="0: any free port (reported on the ready line)")
    parser.add_argument("--log-level", default="WARNING", metavar="LEVEL")
    parser.add_argument("--world", metavar="FILE", default=None,
                        help="the world file shared with the other rovers of a fleet (fleet.mock.world): "
                             "rovers whose bodies touch collide; without it this process's rovers see no other")
    parser.add_argument("--no-watch-parent", action="store_true",
                        help="keep running when the parent process exits (default: stop within a second)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=args.log_level.upper(), stream=sys.stderr,
                        format="%(asctime)s mock[%(process)d] %(levelname)s %(name)s: %(message)s")
    try:
        specs = [RoverSpec.from_dict(json.loads(text)) for text in args.spec]
    except MockSpecError as exc:          # an unknown flavour, a bad field: one line, exit 2
        parser.error(f"--spec: {exc}")
    key_hex = os.environ.get(KEY_ENV)
    key = bytes.fromhex(key_hex) if key_hex else None
    from fleet.mock.process import main as run

    transport = "serial" if args.serial is not None else args.transport
    if transport == "serial" and args.serial is None:
        parser.error("--transport serial needs --serial DEVICE or --serial pty")
    return run(specs, transport=transport, host=args.host, port=args.port, signing_key=key,
               watch_parent=not args.no_watch_parent, serial_device=args.serial, baud=args.baud,
               world=args.world)


if __name__ == "__main__":
    sys.exit(main())
